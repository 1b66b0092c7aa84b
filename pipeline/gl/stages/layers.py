"""Layered rendering (GL 3.2): the primitives of a draw into a layered framebuffer, grouped by the layer
each is drawn into.

A geometry shader writing ``gl_Layer`` gives each output primitive its layer (the provoking vertex's
value, :mod:`pipeline.gl.stages.geometry_shader`); without one every primitive is drawn into layer 0.
GL leaves a layer outside [0, layers) undefined; llvmpipe takes gl_Layer as unsigned and clamps it to
the last layer (``MIN2(layer, fb_max_layer)`` in its setup; measured: -5, -1, 4 and 100 into 4 layers
all draw into layer 3), and so do we. Each layer's primitives keep their numbers and their order, and
layers share nothing, so drawing each layer's primitives in turn into that layer gives GL's picture.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from pipeline.gl.stages.records import Primitives


def drawn_layers(primitives: Primitives, layers: int) -> np.ndarray:
    """(P,) the layer each primitive is drawn into, of a framebuffer of ``layers`` layers (module docstring)."""
    if primitives.layer is None:
        return np.zeros(len(primitives.primitive_id), np.int64)
    return np.minimum(primitives.layer.astype(np.int64) & 0xFFFFFFFF, layers - 1)


def by_layer(primitives: Primitives, layers: int) -> list[tuple[int, Primitives]]:
    """The primitives of each layer that has some, in layer order, as (layer, primitives); layer 0's (none
    of them) for a draw of no primitives. ``gl_primitive_id`` is a map from the primitives' numbers, kept whole."""
    drawn = drawn_layers(primitives, layers)
    present = np.unique(drawn)
    if len(present) <= 1:
        return [(int(present[0]) if len(present) else 0, primitives)]
    groups = []
    for layer in present:
        rows = np.flatnonzero(drawn == layer)
        groups.append((int(layer), replace(primitives, vertices=primitives.vertices[rows],
                                           primitive_id=primitives.primitive_id[rows], layer=primitives.layer[rows],
                                           instance_id=None if primitives.instance_id is None
                                           else primitives.instance_id[rows])))
    return groups
