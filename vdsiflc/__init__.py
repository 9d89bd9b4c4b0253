"""vdsiflc: the VD-SIFLC UUV depth controller as FMI co-simulation FMUs."""

__version__ = "0.1.0"
