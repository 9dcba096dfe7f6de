"""Built-in movement primitives."""
