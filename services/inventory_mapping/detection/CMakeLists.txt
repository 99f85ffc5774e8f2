# services/inventory_mapping/detection
