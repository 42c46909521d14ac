# lvmgort's calls against lvmagp's actors (docs/lvmgort.md), CTest label "gort":
#   gort_unclick_rules  unclick's command-string rules against hand-written command models
#   gort_drive          run.sh: a private broker, `lvmagp sim`, one `lvmagp actor guider` per
#                       telescope, and gort_drive.py driving them as gort does (skipped, exit
#                       77, without rabbitmq-server or python3-pika)
# gort's time-outs are real seconds (60 s for a goto, 180 s to start guiding), which a sanitizer
# build's guider is not held to: the asan test preset leaves the label out.
add_test(NAME gort_unclick_rules COMMAND /usr/bin/python3 -m unittest -v test_unclick_rules
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
add_test(NAME gort_drive COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run.sh $<TARGET_FILE:lvmagp>)
set_tests_properties(gort_unclick_rules PROPERTIES LABELS gort TIMEOUT 60)
# COST: the longest test, started first under `ctest -j`.
set_tests_properties(gort_drive PROPERTIES LABELS gort TIMEOUT 1800 SKIP_RETURN_CODE 77 COST 1000)
