# services/inventory_mapping/tracking
