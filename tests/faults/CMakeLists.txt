# Guiding through the faults `lvmagp run --faults` injects (docs/faults.md, "Faults in a
# deployment"), CTest label "faults":
#   faults_run  run.sh: a private broker, `lvmagp run` on sci's simulator and guider, and
#               drive.py guiding through a guider pause, unwritable frames, a broker restart and
#               a guider crash (skipped, exit 77, without rabbitmq-server or python3-pika)
# Real time (~5 min, mostly waiting): the asan test preset leaves the label out.
add_test(NAME faults_run COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run.sh $<TARGET_FILE:lvmagp>)
set_tests_properties(faults_run PROPERTIES LABELS faults TIMEOUT 900 SKIP_RETURN_CODE 77 COST 900)
