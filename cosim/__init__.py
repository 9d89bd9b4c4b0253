"""cosim: a fixed-step FMI co-simulation master over fmpy (knows nothing of UUVs)."""
