"""rths: an open real-time hybrid simulation workbench built from FMI 2.0 co-simulation FMUs."""
