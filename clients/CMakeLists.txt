add_subdirectory(probe)
add_subdirectory(cli_common)
add_subdirectory(wms)
add_subdirectory(operator)
