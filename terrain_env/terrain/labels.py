"""Names of the multi-label terrain properties, in the order of every label vector.

Owned by the terrain (each material's ``labels`` follow this order) and read by the
classifiers, which must not import the simulator: this module imports nothing.
"""

LABEL_NAMES: tuple[str, ...] = ("roughness", "slippage", "softness", "slope")
