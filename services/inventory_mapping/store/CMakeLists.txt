# services/inventory_mapping/store
