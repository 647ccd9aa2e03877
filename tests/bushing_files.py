"""Small bushing files for the fecharac tests: the shipped layout on a coarse mesh."""


MOONEY_RIVLIN = 'model = "mooney-rivlin"\nC10 = 0.5e6\nC01 = 0.125e6\nD1 = 2.0e-9'
"""The coarse bushing's rubber (``[material]`` lines)."""


def coarse_bushing(name: str = "coarse", *, axial_elements: int = 3, steps: int = 3,
                   cases: tuple[str, ...] = ("radial", "axial", "torsional", "conical"),
                   material: str = MOONEY_RIVLIN) -> str:
    """A cylindrical bushing file (SI units) of 2 × 10 × ``axial_elements`` hexahedra with the
    given load cases in ``steps`` increments each and the ``[material]`` lines ``material``
    (default Mooney–Rivlin)."""
    maxima = {"radial": 0.003, "radial_y": 0.003, "axial": 0.003, "torsional": 0.1745,
              "conical": 0.0873, "conical_y": 0.0873}
    lines = "".join(f"{case} = {{ max = {maxima[case]}, steps = {steps} }}\n" for case in cases)
    return f"""\
name = "{name}"
[geometry]
kind = "cylindrical"
inner_radius = 0.012
outer_radius = 0.030
length = 0.050
[mesh]
radial = 2
circumferential = 10
axial = {axial_elements}
[material]
{material}
[cases]
{lines}"""


def voided_bushing(name: str, cases: str, *, void: tuple[float, float, float] = (0.017, 0.025, 1.6)
                   ) -> str:
    """A cylindrical bushing file (a = 12 mm, b = 30 mm, L = 40 mm, 3 × 16 × 2 hexahedra) with a
    kidney pair along x, ``void`` = (inner radius (m), outer radius (m), span (rad)), and the
    ``[cases]`` lines ``cases``."""
    inner, outer, span = void
    return f"""\
name = "{name}"
[geometry]
kind = "cylindrical"
inner_radius = 0.012
outer_radius = 0.030
length = 0.040
[[geometry.void]]
inner_radius = {inner}
outer_radius = {outer}
span = {span}
direction = 0.0
[mesh]
radial = 3
circumferential = 16
axial = 2
[material]
model = "mooney-rivlin"
C10 = 0.4e6
C01 = 0.1e6
D1 = 2e-9
[cases]
{cases}"""
