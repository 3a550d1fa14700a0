"""JSON Schemas of the output files (copies of the design's contracts, shipped with the package)."""
