# The Python module `aacher`: the package aacher/ with the pybind11 extension aacher._aacher, linked with the host
# library. It lands in <build>/python (use PYTHONPATH=<build>/python). Built for Debian's /usr/bin/python3, whose
# packages (python3-numpy, pybind11-dev, python3-dev) scripts/install-deps.sh installs, not for the first python3
# on PATH; -DPython3_EXECUTABLE=... picks another. Skipped, with the reason, when any of them is missing.
set(AACHER_PYTHON_DIR ${CMAKE_BINARY_DIR}/python CACHE INTERNAL "where the aacher Python package is built")
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "the Python the aacher module is built for")
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
if(Python3_FOUND)
  find_package(pybind11 CONFIG QUIET)
endif()
if(AACHER_SANITIZE)
  set(reason "a sanitizer build (the interpreter would have to preload the ASan runtime)")
elseif(NOT Python3_FOUND)
  set(reason "no Python 3 with headers and NumPy at '${Python3_EXECUTABLE}' (apt-get install python3-dev python3-numpy)")
elseif(NOT pybind11_FOUND)
  set(reason "pybind11 not found (apt-get install pybind11-dev)")
endif()
if(reason)
  message(STATUS "Python module aacher: skipped: ${reason}")
  set(AACHER_PYTHON_SKIPPED "${reason}" CACHE INTERNAL "why the Python module is not built")
  return()
endif()
unset(AACHER_PYTHON_SKIPPED CACHE)
message(STATUS "Python module aacher: for ${Python3_EXECUTABLE} (Python ${Python3_VERSION}, NumPy "
               "${Python3_NumPy_VERSION}, pybind11 ${pybind11_VERSION}), in ${AACHER_PYTHON_DIR}")

# NO_EXTRAS: built with the project's flags, without pybind11's link-time optimisation and stripping.
pybind11_add_module(aacher_python NO_EXTRAS module.cpp convert.cpp)
target_link_libraries(aacher_python PRIVATE aacher_host)
# Not in <build>/plugins, where the host looks for plugin libraries.
set_target_properties(aacher_python PROPERTIES OUTPUT_NAME _aacher LIBRARY_OUTPUT_DIRECTORY ${AACHER_PYTHON_DIR}/aacher)
set(files __init__.py agents.py envs.py gym.py spaces.py)
foreach(file ${files})
  configure_file(aacher/${file} ${AACHER_PYTHON_DIR}/aacher/${file} COPYONLY)
endforeach()

# Installed under <prefix>/lib/python3/dist-packages (Debian's folder for /usr), where the extension's host code
# finds <prefix>/lib/aacher/plugins. The .deb depends on the Python it was built for (cmake/install.cmake).
list(TRANSFORM files PREPEND aacher/)
install(FILES ${files} DESTINATION ${AACHER_INSTALL_PYTHONDIR}/aacher COMPONENT runtime)
install(TARGETS aacher_python LIBRARY DESTINATION ${AACHER_INSTALL_PYTHONDIR}/aacher COMPONENT runtime)
math(EXPR next_minor "${Python3_VERSION_MINOR} + 1")
set(AACHER_PYTHON_DEB_DEPENDS
    "python3 (>= ${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}), python3 (<< ${Python3_VERSION_MAJOR}.${next_minor}), python3-numpy"
    CACHE INTERNAL "the .deb's dependencies for the Python module")
