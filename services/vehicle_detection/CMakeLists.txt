# services/vehicle_detection: targets are listed here as they are built.
