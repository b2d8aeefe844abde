"""Run-file input/output: sample records, the HDF5 writer/reader and checkpoints."""
