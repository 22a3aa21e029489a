"""Array kernels shared by the stages: geometry, grids, growable buffers, sRGB."""
