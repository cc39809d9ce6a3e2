# The Python package `maghead` (pybind11 bindings over the library, plus the pure-Python layer in maghead/).
# Built whenever a Python 3 interpreter with its development files and pybind11 are found; otherwise skipped with
# a message (the rest of the project does not need Python).
#
# Build tree: ${CMAKE_BINARY_DIR}/python/maghead/ holds the package (PYTHONPATH=build/python).
# Install:    ${CMAKE_INSTALL_PREFIX}/${MAGHEAD_PYTHON_INSTALL_DIR}/maghead/.

# Debian's interpreter sees Debian's python3-numpy/-pybind11/-pytest; a pyenv or venv python3 first on PATH
# usually does not. Prefer /usr/bin/python3 unless the user chose one (-DPython3_EXECUTABLE=...).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
if(NOT Python3_FOUND)
  message(STATUS "maghead Python package: skipped (no Python 3 interpreter with development files)")
  return()
endif()
# pybind11's own FindPython path, with the interpreter found above.
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "maghead Python package: skipped (pybind11 not found; Debian: pybind11-dev)")
  return()
endif()
message(STATUS "maghead Python package: ${Python3_EXECUTABLE} (Python ${Python3_VERSION}), pybind11 ${pybind11_VERSION}")

set(package_dir ${CMAKE_CURRENT_BINARY_DIR}/maghead)

pybind11_add_module(_maghead src/module.cpp src/field.cpp src/heading.cpp src/output_arrays.cpp src/models.cpp src/ahrs.cpp src/per_sample.cpp src/simulate.cpp)
target_link_libraries(_maghead PRIVATE maghead::maghead fmt::fmt-header-only maghead_build_flags)
target_compile_definitions(_maghead PRIVATE MAGHEAD_VERSION="${PROJECT_VERSION}")
# pybind11 headers trip -Wshadow/-Wconversion; the project's own code is checked by the other targets.
target_compile_options(_maghead PRIVATE -Wno-shadow -Wno-conversion)
set_target_properties(_maghead PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${package_dir})

# Install into the prefix's site-packages (posix_prefix scheme: lib/python3.X/site-packages), unless set.
if(NOT MAGHEAD_PYTHON_INSTALL_DIR)
  execute_process(
    COMMAND ${Python3_EXECUTABLE} -c
            "import sysconfig; print(sysconfig.get_path('platlib', 'posix_prefix', vars={'base': '', 'platbase': ''}).lstrip('/'))"
    OUTPUT_VARIABLE detected OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0 OR detected STREQUAL "")
    set(detected lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages)
  endif()
  set(MAGHEAD_PYTHON_INSTALL_DIR ${detected} CACHE STRING "Where `cmake --install` puts the maghead package, relative to the prefix")
endif()
# The pure-Python files, copied next to the extension at build time (so edits need only a rebuild).
set(py_files __init__.py plot.py __init__.pyi py.typed)
set(copied)
foreach(f IN LISTS py_files)
  add_custom_command(OUTPUT ${package_dir}/${f}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/maghead/${f}
                             ${package_dir}/${f}
                     DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/maghead/${f})
  list(APPEND copied ${package_dir}/${f})
  install(FILES maghead/${f} DESTINATION ${MAGHEAD_PYTHON_INSTALL_DIR}/maghead COMPONENT python)
endforeach()
add_custom_target(maghead_python_files ALL DEPENDS ${copied})
add_dependencies(_maghead maghead_python_files)

install(TARGETS _maghead LIBRARY DESTINATION ${MAGHEAD_PYTHON_INSTALL_DIR}/maghead COMPONENT python)

# pytest through CTest: skipped (exit 77) when pytest or numpy is missing for this interpreter.
if(MAGHEAD_BUILD_TESTS)
  get_filename_component(shared_dir ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)
  add_test(NAME python_pytest
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/python/run_pytest.py ${PROJECT_SOURCE_DIR}/tests/python)
  set_tests_properties(python_pytest PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};MPLBACKEND=Agg;MAGHEAD_TEST_DATA_DIR=${PROJECT_SOURCE_DIR}/tests/data;MAGHEAD_SHARED_DIR=${shared_dir};MAGHEAD_SOURCE_DIR=${PROJECT_SOURCE_DIR};MAGHEAD_CLI=$<$<TARGET_EXISTS:maghead_app>:$<TARGET_FILE:maghead_app>>")
endif()
