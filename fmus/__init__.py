"""The FMU build tool: variable lists -> modelDescription.xml + C header -> compiled, zipped FMUs."""
