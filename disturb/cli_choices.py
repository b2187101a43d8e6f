"""The names and defaults the command line's help shows, importable without numpy.

`disturb --help` and `disturb COMMAND --help` print these before any model module is
imported (start-up in a fraction of a second). The configuration schema takes its units and
date from here; the other tuples mirror the package's own tables, which stay the ones the
code uses: tests/test_startup.py checks that they agree.
"""

# The length units of a mesh (`spacecraft.units`, the keys of `geometry.UNITS`), and the
# files a mesh is read from (`geometry.MESH_SUFFIXES`).
MESH_UNITS = ("m", "cm", "mm", "in")
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".glb", ".gltf", ".off")
# Keys of `materials.LIBRARY`.
MATERIALS = ("aluminium", "mli", "solar-cell", "white-paint", "black-paint")
# Keys of `atmosphere.MODELS`.
ATMOSPHERE_MODELS = ("seed", "exponential", "nrlmsis")
# The default of `environment.date` (NRLMSIS).
DEFAULT_DATE = "2026-01-01T00:00:00"
