# Which Python the module is built for. find_package(Python) takes the first python3 on the PATH;
# where that one cannot import numpy (a pyenv's, a virtualenv's), the module would build but never
# import, and its tests would not run. So before find_package, unless -DPython_EXECUTABLE names
# one, kiln looks for an interpreter that has what it needs and says which it chose.

# Sets ${out} to the modules `python` lacks of numpy (the module's), pytest (its tests, where
# `with_tests`) and its C headers (Python.h, to build against), as a list; empty when it has all.
function(kiln_python_lacks python with_tests out)
  set(probe [=[
import importlib.util, os, sys, sysconfig
names = ["numpy"] + (["pytest"] if sys.argv[1] == "1" else [])
lacks = [n for n in names if importlib.util.find_spec(n) is None]
if not os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")):
    lacks.append("Python.h")
print(";".join(lacks), end="")
]=])
  execute_process(COMMAND ${python} -c "${probe}" ${with_tests} RESULT_VARIABLE failed OUTPUT_VARIABLE lacks
                  ERROR_QUIET)
  if(failed)
    set(lacks "a working interpreter")
  endif()
  set(${out} "${lacks}" PARENT_SCOPE)
endfunction()

# Sets Python_EXECUTABLE (cached) to the first interpreter that lacks nothing: the first python3 on
# `search_path` (what find_package would take), else any other python3 there, else those in
# `fallbacks`. None: the first is kept, and a warning names what it lacks and the flag to pass.
function(kiln_choose_python search_path fallbacks with_tests)
  set(candidates)
  foreach(dir IN LISTS search_path)
    if(EXISTS "${dir}/python3" AND NOT IS_DIRECTORY "${dir}/python3")
      list(APPEND candidates "${dir}/python3")
    endif()
  endforeach()
  foreach(python IN LISTS fallbacks)
    if(EXISTS "${python}")
      list(APPEND candidates "${python}")
    endif()
  endforeach()
  list(REMOVE_DUPLICATES candidates)
  if(NOT candidates)
    return()  # find_package says there is none
  endif()
  list(GET candidates 0 first)
  kiln_python_lacks("${first}" ${with_tests} first_lacks)
  if(NOT first_lacks)
    return()  # the one find_package takes will do
  endif()
  string(REPLACE ";" ", " first_says "${first_lacks}")
  set(needs "numpy and Python.h")
  if(with_tests)
    set(needs "numpy, pytest and Python.h")
  endif()
  foreach(python IN LISTS candidates)
    kiln_python_lacks("${python}" ${with_tests} lacks)
    if(NOT lacks)
      set(Python_EXECUTABLE "${python}" CACHE FILEPATH "the Python the module is built for" FORCE)
      message(STATUS "Python: ${first} (first on the PATH) lacks ${first_says}; building the module for "
                     "${python} instead, which has ${needs} (-DPython_EXECUTABLE=... picks another)")
      return()
    endif()
  endforeach()
  message(WARNING "Python: ${first} (first on the PATH) lacks ${first_says}, and no other python3 found has "
                  "them: the module will not import and its tests are skipped. Install them for it, or pass "
                  "-DPython_EXECUTABLE=/path/to/python3 naming one that has them (Debian: apt-get install "
                  "python3-dev python3-numpy python3-pytest, then -DPython_EXECUTABLE=/usr/bin/python3).")
endfunction()
