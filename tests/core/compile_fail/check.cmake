# Compiles SOURCE and passes only if the compiler fails with a message matching EXPECT.
execute_process(
  COMMAND ${CXX} -std=c++20 -fsyntax-only -I${INCLUDE} -I${EIGEN} ${SOURCE}
  RESULT_VARIABLE result OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(result EQUAL 0)
  message(FATAL_ERROR "${SOURCE} compiled, but it must not")
endif()
string(FIND "${err}" "${EXPECT}" found)
if(found EQUAL -1)
  message(FATAL_ERROR "${SOURCE} failed without the expected message \"${EXPECT}\":\n${err}")
endif()
message(STATUS "${SOURCE}: rejected with \"${EXPECT}\"")
