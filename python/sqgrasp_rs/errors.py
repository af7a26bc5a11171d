"""The exception hierarchy of sqgrasp_rs.

``SqgraspError`` is the base of everything the package raises on purpose:

- ``InputError`` (also a ``ValueError``): a malformed argument (shape, dtype, NaN, range);
- ``MeshError``: a file or mesh that cannot be used (missing, empty, corrupt, degenerate, mis-scaled);
- ``FitError``: points a superquadric cannot be fitted to, or a failed fit or decomposition;
- ``HandError``: an invalid hand description;
- ``PlanError``: impossible planning parameters or a failed plan.

The classes are defined in the Rust extension so the core raises them directly.
"""

from ._core import FitError, HandError, InputError, MeshError, PlanError, SqgraspError

__all__ = ["FitError", "HandError", "InputError", "MeshError", "PlanError", "SqgraspError"]
