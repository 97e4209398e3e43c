"""rths: an open real-time hybrid simulation workbench built from FMI co-simulation FMUs."""
