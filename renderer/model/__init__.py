"""The scene model: scenes, polygon batches, operations on them, cells, source faces."""
