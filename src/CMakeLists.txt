# The maghead library, one static library per layer (docs/architecture.md), linked in the layering order:
#   core <- geomag <- calibration <- pipeline <- budget   (and the CLI, src/cli, above them all)
# A layer sees only its own public headers and those of the layers below it: each layer's headers are linked
# into build/layers/<layer>/include, and a layer's include path holds only its own tree and (through its PUBLIC
# links) those of the layers below. An include that points the wrong way is "No such file" at compile time; a
# relative include into another layer's directory ("../x/y.hpp") fails the layer check below.
# `maghead::maghead` (an INTERFACE umbrella over all layers, with maghead/maghead.hpp) is the target users link.

set(MAGHEAD_LAYER_ROOT ${PROJECT_BINARY_DIR}/layers)
file(REMOVE_RECURSE ${MAGHEAD_LAYER_ROOT})  # rebuilt below: a header that moved layer leaves no stale link
set_property(GLOBAL PROPERTY MAGHEAD_LAYERS "")
set_property(GLOBAL PROPERTY MAGHEAD_OWNED_HEADERS "")

# maghead_layer(NAME SOURCES src... HEADERS hdr... [USES lower layers...])
#   A static library maghead_<NAME> (alias maghead::<NAME>) from SOURCES (relative to the calling directory),
#   owning the public headers HEADERS (paths under include/maghead/), linked PUBLIC to the layers it USES.
function(maghead_layer name)
  cmake_parse_arguments(L "" "" "SOURCES;HEADERS;USES" ${ARGN})
  add_library(maghead_${name} STATIC ${L_SOURCES})
  add_library(maghead::${name} ALIAS maghead_${name})
  set_target_properties(maghead_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME ${name})
  target_compile_features(maghead_${name} PUBLIC cxx_std_20)
  set(inc ${MAGHEAD_LAYER_ROOT}/${name}/include)
  file(MAKE_DIRECTORY ${inc}/maghead)
  foreach(h IN LISTS L_HEADERS)
    set(src ${PROJECT_SOURCE_DIR}/include/maghead/${h})
    if(NOT EXISTS ${src})
      message(FATAL_ERROR "layer ${name}: header include/maghead/${h} does not exist")
    endif()
    get_filename_component(dir ${inc}/maghead/${h} DIRECTORY)
    file(MAKE_DIRECTORY ${dir})
    file(CREATE_LINK ${src} ${inc}/maghead/${h} SYMBOLIC)
    set_property(GLOBAL APPEND PROPERTY MAGHEAD_OWNED_HEADERS ${h})
  endforeach()
  target_include_directories(maghead_${name} PUBLIC $<BUILD_INTERFACE:${inc}>
                                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  set(uses "")
  foreach(u IN LISTS L_USES)
    list(APPEND uses maghead_${u})
  endforeach()
  target_link_libraries(maghead_${name}
    PUBLIC ${uses} Eigen3::Eigen
    PRIVATE $<BUILD_INTERFACE:maghead_build_flags> $<BUILD_INTERFACE:fmt::fmt-header-only>
            $<BUILD_INTERFACE:FastFloat::fast_float> Threads::Threads)
  set_property(GLOBAL APPEND PROPERTY MAGHEAD_LAYERS ${name})
  set_property(GLOBAL PROPERTY MAGHEAD_LAYER_DIR_${name} ${CMAKE_CURRENT_SOURCE_DIR})
endfunction()

add_subdirectory(core)
add_subdirectory(geomag)
add_subdirectory(calibration)
add_subdirectory(pipeline)
add_subdirectory(budget)
add_subdirectory(ahrs)

# Every public header belongs to exactly one layer (or is the umbrella header).
file(GLOB_RECURSE all_headers RELATIVE ${PROJECT_SOURCE_DIR}/include/maghead ${PROJECT_SOURCE_DIR}/include/maghead/*.hpp)
get_property(owned GLOBAL PROPERTY MAGHEAD_OWNED_HEADERS)
foreach(h IN LISTS all_headers)
  set(n 0)
  foreach(o IN LISTS owned)
    if(o STREQUAL h)
      math(EXPR n "${n} + 1")
    endif()
  endforeach()
  if(NOT h STREQUAL "maghead.hpp" AND NOT n EQUAL 1)
    message(FATAL_ERROR "include/maghead/${h} is owned by ${n} layers: list it in the HEADERS of exactly one "
                        "maghead_layer() (src/<layer>/CMakeLists.txt)")
  endif()
endforeach()

# The umbrella: maghead::maghead = every layer + maghead/maghead.hpp.
get_property(layers GLOBAL PROPERTY MAGHEAD_LAYERS)
set(umbrella_inc ${MAGHEAD_LAYER_ROOT}/umbrella/include)
file(MAKE_DIRECTORY ${umbrella_inc}/maghead)
file(CREATE_LINK ${PROJECT_SOURCE_DIR}/include/maghead/maghead.hpp ${umbrella_inc}/maghead/maghead.hpp SYMBOLIC)
add_library(maghead INTERFACE)
add_library(maghead::maghead ALIAS maghead)
target_include_directories(maghead INTERFACE $<BUILD_INTERFACE:${umbrella_inc}>
                                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set(layer_targets "")
foreach(l IN LISTS layers)
  list(APPEND layer_targets maghead_${l})
endforeach()
target_link_libraries(maghead INTERFACE ${layer_targets})
set(MAGHEAD_LAYER_TARGETS ${layer_targets} PARENT_SCOPE)

# The layer check: no source includes a header of another directory by relative path.
set(layer_dirs "")
foreach(l IN LISTS layers)
  get_property(d GLOBAL PROPERTY MAGHEAD_LAYER_DIR_${l})
  list(APPEND layer_dirs ${d})
endforeach()
list(APPEND layer_dirs ${CMAKE_CURRENT_SOURCE_DIR}/cli)
set(checked "")
foreach(d IN LISTS layer_dirs)
  file(GLOB_RECURSE files CONFIGURE_DEPENDS ${d}/*.cpp ${d}/*.hpp)
  list(APPEND checked ${files})
endforeach()
string(REPLACE ";" "\n" checked_lines "${checked}")
file(WRITE ${MAGHEAD_LAYER_ROOT}/checked_files.txt "${checked_lines}\n")
add_custom_command(OUTPUT ${MAGHEAD_LAYER_ROOT}/check.stamp
  COMMAND ${CMAKE_COMMAND} -DLIST=${MAGHEAD_LAYER_ROOT}/checked_files.txt -DSTAMP=${MAGHEAD_LAYER_ROOT}/check.stamp
          -P ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake
  DEPENDS ${checked} ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake
  COMMENT "Checking the layering of src/ (no relative includes across directories)" VERBATIM)
add_custom_target(maghead_layer_check ALL DEPENDS ${MAGHEAD_LAYER_ROOT}/check.stamp)
foreach(t IN LISTS layer_targets)
  add_dependencies(${t} maghead_layer_check)
endforeach()
