"""NSGA-II tuning of the controller FMU's start parameters through the co-simulation master."""
