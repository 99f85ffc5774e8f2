# services/inventory_mapping/depth
