# services/simulator: the warehouse digital twin.
add_subdirectory(camera)
