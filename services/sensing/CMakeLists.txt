# services/sensing: targets are listed here as they are built.
