# The guider's whole sequence (autofocus, acquisition, guiding) on INDI's simulators through
# `lvmagp actor KIND --driver indi` and `lvmagp actor guider` over a private broker, CTest label
# "indi_sequence" (run.sh; skipped, exit 77, without indi-bin, rabbitmq-server or astropy).
# INDI's simulators run in real seconds, which a sanitizer build's guider is not held to: the
# asan test preset leaves the label out.
add_test(NAME indi_sequence COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run.sh $<TARGET_FILE:lvmagp>)
set_tests_properties(indi_sequence PROPERTIES LABELS indi_sequence TIMEOUT 1500
  SKIP_RETURN_CODE 77 COST 900)
