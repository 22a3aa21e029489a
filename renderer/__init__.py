"""The viewing pipeline of a polyhedral batch renderer (Paoluzzi, ch. 10).

Stages, in the order data flows through them (``pipeline.stages`` builds the list of one
render from its options):

    scene -> [parts] -> world | bsp -> view -> clip -> project -> cull -> [depthsort]
          -> device -> raster -> shade | fragments -> export

Each stage is a function from one struct-of-arrays batch to the next; the hot loops are
numba kernels over flat arrays (see ``runtime/jit.py``). ``options`` declares what a render
can be asked to do; ``export`` registers the output formats. ARCHITECTURE.md maps the
wings: runtime, kernels, model, stages, hsr, shading, load, export, jobs.
"""

__version__ = "0.5.0"
