# services/inventory_mapping/map
