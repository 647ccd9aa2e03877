"""fecharac: finite-element characterisation of rubber bushings.

Nearly incompressible hyperelastic rubber on mixed displacement-pressure hexahedra
(the equivalent of ABAQUS C3D8H), rigid-sleeve load cases giving force-displacement
curves with their design derivatives (material constants and dimensions, by the adjoint
method), and their fit into stiffness tables read by :mod:`mbsim`.

Importing the package is cheap; the FE machinery lives in submodules.
"""

__version__ = "0.1.0"
