add_subdirectory(eval)
add_subdirectory(integration)
