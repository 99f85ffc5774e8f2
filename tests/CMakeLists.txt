add_subdirectory(eval)
add_subdirectory(integration)
add_subdirectory(deploy)
add_subdirectory(e2e)
