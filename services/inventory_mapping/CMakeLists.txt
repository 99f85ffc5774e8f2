# services/inventory_mapping: detector, tracker, lidar depth, the 3D map creator, sessions in SQLite.
add_subdirectory(detection)
add_subdirectory(tracking)
add_subdirectory(depth)
add_subdirectory(map)
add_subdirectory(scoring)
add_subdirectory(store)
add_subdirectory(pipeline)
add_subdirectory(service)
