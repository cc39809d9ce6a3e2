# The fault-injection shim (LD_PRELOAD; see fault_shim.cpp) and the tests that run programs under it.
# Built without the sanitizer flags: it is preloaded into sanitized and plain programs alike.
add_library(maghead_fault_shim SHARED fault_shim.cpp)
target_link_libraries(maghead_fault_shim PRIVATE ${CMAKE_DL_LIBS})
set_target_properties(maghead_fault_shim PROPERTIES PREFIX "" OUTPUT_NAME "fault_shim")

add_executable(csv_probe csv_probe.cpp)
target_link_libraries(csv_probe PRIVATE maghead::maghead maghead_build_flags)

maghead_add_test(fault_tests csv_fault_test.cpp)
add_dependencies(fault_tests maghead_fault_shim csv_probe)
target_compile_definitions(fault_tests PRIVATE MAGHEAD_FAULT_SHIM="$<TARGET_FILE:maghead_fault_shim>"
                                               MAGHEAD_CSV_PROBE="$<TARGET_FILE:csv_probe>")

# The fault-injection lane: every command that reads or writes a file or a stream, with reads and writes failing at
# chosen offsets (every_command.sh says what must hold).
if(TARGET maghead_app)
  add_test(NAME fault.every_command
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/every_command.sh $<TARGET_FILE:maghead_app>
                   $<TARGET_FILE:maghead_fault_shim>)
  set_tests_properties(fault.every_command PROPERTIES TIMEOUT 600)
endif()
