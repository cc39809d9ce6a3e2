add_executable(maghead_app main.cpp)
set_target_properties(maghead_app PROPERTIES OUTPUT_NAME maghead)
target_link_libraries(maghead_app PRIVATE maghead_cli maghead_build_flags)
install(TARGETS maghead_app RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
