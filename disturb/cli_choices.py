"""The names and defaults the command line's help shows, importable without numpy.

`disturb --help` and `disturb COMMAND --help` print these before any model module is
imported (start-up in a fraction of a second). Each tuple mirrors the package's own
table, which stays the one that the code uses: tests/test_startup.py checks that they agree.
"""

# Keys of `geometry.UNITS` and `geometry.MESH_SUFFIXES`.
MESH_UNITS = ("m", "cm", "mm", "in")
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".glb", ".gltf", ".off")
# Keys of `materials.LIBRARY`.
MATERIALS = ("aluminium", "mli", "solar-cell", "white-paint", "black-paint")
# Keys of `atmosphere.MODELS`.
ATMOSPHERE_MODELS = ("seed", "exponential", "nrlmsis")
# `SCHEMA["environment"]["date"].default` of `config.py`.
DEFAULT_DATE = "2026-01-01T00:00:00"
