"""Road surface: profile, gradient (vs finite differences), layout. Bad road files: the corpus
in test_vehicle_inputs.py."""

import numpy as np

from mbsim.vehicle.road import Bump, Road, read_road

DATA = __import__("pathlib").Path(__file__).resolve().parents[1] / "data" / "roads"


def _road(**kw):
    b = Bump(x_start=2.0, length=1.0, height=0.1, y_min=0.2, y_max=1.5)
    return Road(name="t", length=20.0, settling_distance=1.0, lateral_ramp=0.1, bumps=(b,), **kw)


def test_half_cosine_profile_values():
    road = _road()
    x = np.array([1.9, 2.0, 2.25, 2.5, 3.0, 3.1])
    z = road.height(x, np.full_like(x, 0.74))
    expected = [0.0, 0.0, 0.05, 0.1, 0.0, 0.0]
    assert np.allclose(z, expected, atol=1e-15)
    # outside the lateral band plus ramp the road is flat; half height in the middle of the ramp
    assert road.height(2.5, 1.7) == 0.0
    assert np.isclose(road.height(2.5, 1.55), 0.05)
    assert road.height(2.5, -0.74) == 0.0


def test_gradient_matches_finite_differences():
    road = _road()
    rng = np.random.default_rng(1)
    x = rng.uniform(1.9, 3.1, 200)
    y = rng.uniform(0.05, 1.65, 200)
    h = 1e-6
    _, zx, zy = road.height_and_gradient(x, y)
    fdx = (road.height(x + h, y) - road.height(x - h, y)) / (2 * h)
    fdy = (road.height(x, y + h) - road.height(x, y - h)) / (2 * h)
    assert np.allclose(zx, fdx, atol=1e-7)
    assert np.allclose(zy, fdy, atol=1e-7)


def test_ten_bumps_alternate_tracks_and_excite_roll():
    road = read_road(DATA / "ten_bumps.toml")
    assert len(road.bumps) == 10 and all(b.height == 0.1 for b in road.bumps)
    peaks = np.array([b.x_start + 0.5 * b.length for b in road.bumps])
    left = road.height(peaks, np.full(10, 0.74))
    right = road.height(peaks, np.full(10, -0.74))
    assert np.allclose(left + right, 0.1)          # exactly one wheel track at each bump
    assert np.all(np.diff(left > 0))               # alternating left/right
    assert road.bumps[0].x_start >= 1.0            # flat approach


def test_flat_road_is_long_enough_for_five_seconds_at_120_kmh():
    road = read_road(DATA / "flat.toml")
    assert not road.bumps
    assert road.height(np.linspace(0, 250, 11), 0.3).max() == 0.0
    ride = road.ride_end(2.60)                      # front-axle travel of a ride
    assert ride / (120 / 3.6) >= 5.0 and road.length >= ride


def _write(tmp_path, text):
    p = tmp_path / "road.toml"
    p.write_text(text)
    return p


HEAD = '[road]\nname = "r"\nlength = 50.0\nsettling_distance = 5.0\nlateral_ramp = 0.1\n'
BUMP = "[[bump]]\nx_start = {x}\nlength = {L}\nheight = 0.1\ny_min = 0.2\ny_max = 1.5\n"


def test_bumps_on_different_tracks_may_share_x(tmp_path):
    other = BUMP.format(x=5.0, L=1.0).replace("y_min = 0.2", "y_min = -1.5").replace("y_max = 1.5", "y_max = -0.2")
    road = read_road(_write(tmp_path, HEAD + BUMP.format(x=5.0, L=1.0) + other))
    assert np.isclose(road.height(5.5, 0.74), 0.1) and np.isclose(road.height(5.5, -0.74), 0.1)
