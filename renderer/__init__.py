"""The viewing pipeline of a polyhedral batch renderer (Paoluzzi, ch. 10).

Stages, in the order data flows through them:

    scene  ->  view  ->  clip  ->  project  ->  cull  ->  hsr  ->  raster  ->  shade  ->  export

Each stage is a function from one struct-of-arrays batch to the next; the hot loops are
numba kernels over flat arrays (see ``renderer.jit``).
"""

__version__ = "0.1.0"
