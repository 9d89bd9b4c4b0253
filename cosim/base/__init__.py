"""The layer beneath the master and the FMU build chain, which uses neither (tests/test_layers.py):
result folders and the file rule, held temporary files, archives, the one grammar of numbers,
strict TOML, the document model, interrupts and guarded streams, progress, the memory and disk
budget, child processes, the refusal every input error is, and the command line's runner."""
