# cmake -P: kiln_choose_python (cmake/KilnPython.cmake) against PATHs laid out in a scratch folder,
# as a pyenv lays one out: a python3 first on the PATH that cannot import numpy, the one that can
# after it. -DGOOD=the configured interpreter (it has numpy, pytest and Python.h), -DSOURCE_DIR,
# -DSCRATCH. Fails (FATAL_ERROR) on the first wrong choice.
include(${SOURCE_DIR}/cmake/KilnPython.cmake)

if(CASE STREQUAL "none")  # run by case 5 below, which reads the warning this prints
  kiln_choose_python("${SCRATCH}/shims" "" 1)
  if(DEFINED Python_EXECUTABLE)
    message(FATAL_ERROR "chose '${Python_EXECUTABLE}' though none has numpy")
  endif()
  return()
endif()

kiln_python_lacks(${GOOD} 1 good_lacks)
if(good_lacks)
  message(STATUS "SKIP: ${GOOD} itself lacks ${good_lacks}")
  return()
endif()

# A python3 without its site packages (numpy, pytest) first; the good one in the next folder.
file(REMOVE_RECURSE ${SCRATCH})
file(WRITE ${SCRATCH}/shims/python3 "#!/bin/sh\nexec ${GOOD} -S \"$@\"\n")
file(CHMOD ${SCRATCH}/shims/python3 PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE)
file(MAKE_DIRECTORY ${SCRATCH}/bin)
file(CREATE_LINK ${GOOD} ${SCRATCH}/bin/python3 SYMBOLIC)

kiln_python_lacks(${SCRATCH}/shims/python3 1 lacks)
if(NOT lacks STREQUAL "numpy;pytest")
  message(FATAL_ERROR "the shim should lack numpy and pytest; it lacks '${lacks}'")
endif()

# 1. The shim first on the PATH: the next folder's python3 is chosen.
unset(Python_EXECUTABLE CACHE)
unset(Python_EXECUTABLE)
kiln_choose_python("${SCRATCH}/shims;${SCRATCH}/bin" "" 1)
if(NOT Python_EXECUTABLE STREQUAL "${SCRATCH}/bin/python3")
  message(FATAL_ERROR "chose '${Python_EXECUTABLE}', not ${SCRATCH}/bin/python3 after the shim")
endif()

# 2. Only the shim on the PATH: a fallback outside it (Debian's /usr/bin/python3) is chosen.
unset(Python_EXECUTABLE CACHE)
unset(Python_EXECUTABLE)
kiln_choose_python("${SCRATCH}/shims" "${SCRATCH}/bin/python3" 1)
if(NOT Python_EXECUTABLE STREQUAL "${SCRATCH}/bin/python3")
  message(FATAL_ERROR "chose '${Python_EXECUTABLE}', not the fallback ${SCRATCH}/bin/python3")
endif()

# 3. A good first one is left to find_package (nothing set).
unset(Python_EXECUTABLE CACHE)
unset(Python_EXECUTABLE)
kiln_choose_python("${SCRATCH}/bin;${SCRATCH}/shims" "" 1)
if(DEFINED Python_EXECUTABLE)
  message(FATAL_ERROR "set Python_EXECUTABLE to '${Python_EXECUTABLE}' though the first one has everything")
endif()

# 4. Without tests, pytest is not asked for: the shim still lacks numpy, so bin's is chosen.
kiln_python_lacks(${SCRATCH}/shims/python3 0 lacks)
if(NOT lacks STREQUAL "numpy")
  message(FATAL_ERROR "without tests the shim should lack numpy alone; it lacks '${lacks}'")
endif()

# 5. None has them: nothing is chosen, and the warning names the shim, what it lacks and the flag.
execute_process(COMMAND ${CMAKE_COMMAND} -DCASE=none -DGOOD=${GOOD} -DSOURCE_DIR=${SOURCE_DIR} -DSCRATCH=${SCRATCH}
                        -P ${CMAKE_CURRENT_LIST_FILE}
                RESULT_VARIABLE failed OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(REGEX REPLACE "[ \n]+" " " err "${err}")  # CMake wraps a warning's lines
foreach(said "${SCRATCH}/shims/python3 (first on the PATH) lacks numpy, pytest" "-DPython_EXECUTABLE=/path/to/python3")
  string(FIND "${err}" "${said}" at)
  if(failed OR at LESS 0)
    message(FATAL_ERROR "with no good interpreter the warning should say '${said}'; it said: ${err}${out}")
  endif()
endforeach()
message(STATUS "python choice: all cases as expected")
