"""The names the command line and the configuration schema accept, importable without numpy.

`disturb --help` prints these before any model module is imported, and the schema
(`config`) validates against them without importing the models (start-up in a fraction of a
second). Each list is kept here once: the modules that implement the names take them from
here (`geometry.UNITS`, `materials.LIBRARY`, `atmosphere.MODELS`). The gas-surface models
carry their own names and `tpmc.KERNEL_PARAMETERS` pairs each kernel with its parameters:
tests/test_startup.py checks that those agree with the lists here.
"""

# The length units of a mesh (`spacecraft.units`, the keys of `geometry.UNITS`), and the
# files a mesh is read from (`geometry.MESH_SUFFIXES`).
MESH_UNITS = ("m", "cm", "mm", "in")
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".glb", ".gltf", ".off")
# Built-in materials (the keys of `materials.LIBRARY`).
MATERIALS = ("aluminium", "mli", "solar-cell", "white-paint", "black-paint")
# Atmosphere models (the keys of `atmosphere.MODELS`).
ATMOSPHERE_MODELS = ("seed", "exponential", "nrlmsis")
# Gas-surface interaction models (`models.gas_surface`, the keys of `gas_surface.MODELS`).
GAS_SURFACE_MODELS = ("schaaf-chambre", "sentman", "dria", "cll", "newton", "cook", "maxwell")
# Where the gas-surface models' energy accommodation comes from (`environment.accommodation`).
ACCOMMODATION = ("fixed", "goodman", "langmuir")
# Scattering kernels of the TPMC test molecules (`tpmc.kernel`): "auto" (that of
# models.gas_surface), then the keys of `tpmc.KERNEL_PARAMETERS`.
TPMC_KERNELS = ("auto", "specular", "schaaf-chambre", "maxwell", "cll", "sentman", "dria", "cook", "newton")
# The default of `environment.date` (NRLMSIS).
DEFAULT_DATE = "2026-01-01T00:00:00"
