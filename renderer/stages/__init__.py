"""The pipeline stages before hidden-surface removal: view, camera, transform, clip, project, cull, raster."""
