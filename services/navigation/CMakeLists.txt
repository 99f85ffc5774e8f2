# services/navigation: targets are listed here as they are built.
