"""The pipeline's stages, one module each, in GL order.

fetch -> vertex -> assembly -> clip -> ndc -> viewport -> cull (triangles) or
setup (points, lines) -> raster -> interpolate -> fragment -> per_fragment.
Each is a plain function from one record of ``records.py`` to the next.
"""
