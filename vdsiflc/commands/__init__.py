"""The commands of the command line (vdsiflc.cli): simulate, export, reproduce, tune (with the
tuning run folder it shares with reproduce) and pick. They are the only modules that build FMUs,
print, or write result folders; nothing but vdsiflc.cli imports them (tests/test_layers.py)."""
