# Runs CMD SUBCOMMAND [OPTION] [OPTION2] ARG (SUBCOMMAND defaults to check) and fails unless it exits
# EXPECT_RC with EXPECT_TEXT on stderr.
if(NOT SUBCOMMAND)
  set(SUBCOMMAND check)
endif()
execute_process(COMMAND ${CMD} ${SUBCOMMAND} ${OPTION} ${OPTION2} ${ARG} RESULT_VARIABLE rc ERROR_VARIABLE err OUTPUT_VARIABLE out
  TIMEOUT 20)
if(NOT rc EQUAL EXPECT_RC)
  message(FATAL_ERROR "exit code ${rc}, expected ${EXPECT_RC}\nstderr: ${err}")
endif()
string(FIND "${err}" "${EXPECT_TEXT}" pos)
if(pos EQUAL -1)
  message(FATAL_ERROR "stderr does not contain '${EXPECT_TEXT}': ${err}")
endif()
