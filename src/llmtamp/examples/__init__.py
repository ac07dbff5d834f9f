"""Small PDDLStream problems written for tests, benchmarks and the MODEL-design worked example."""
