"""The modes document: one JSON structure for every model's modes (issue #9, task 4)."""

import json

import numpy as np
import scipy.linalg

from mbsim.model import ModelBuilder
from mbsim.modes import modes_document
from mbsim.statics import static_equilibrium

G = 9.81
M1, M2, K1, K2, C1 = 4.0, 1.0, 4000.0, 900.0, 8.0


def _two_masses():
    """Two masses sliding on vertical guides: ground –k1, c1– lower –k2– upper."""
    b = ModelBuilder(gravity=(0.0, 0.0, -G))
    b.body("lower", mass=M1, inertia=(0.01, 0.01, 0.01), position=(0.0, 0.0, -0.5))
    b.body("upper", mass=M2, inertia=(0.01, 0.01, 0.01), position=(0.0, 0.0, 0.0))
    for name in ("lower", "upper"):
        z = -0.5 if name == "lower" else 0.0
        b.joint(f"guide_{name}", type="translational", bodies=("ground", name), point=(0, 0, z),
                axis=(0, 0, 1))
    b.force("k1", type="spring_damper", bodies=("ground", "lower"), point=(0, 0, -1.0),
            point_j=(0, 0, -0.5), free_length=0.5, stiffness=K1, damping=C1)
    b.force("k2", type="spring_damper", bodies=("lower", "upper"), point=(0, 0, -0.5),
            point_j=(0, 0, 0.0), free_length=0.5, stiffness=K2)
    return b.build()


def _phase(model, shape):
    """Whether the two masses move together or against each other."""
    return "in phase" if np.real(shape[0, 2] * np.conj(shape[1, 2])) > 0 else "out of phase"


def test_document_structure_frequencies_and_labels():
    model = _two_masses()
    doc = modes_document(model, static_equilibrium(model), label=_phase, name="two masses")
    json.dumps(doc, allow_nan=False)                               # JSON-ready as it is
    assert list(doc) == ["model", "degrees_of_freedom", "real_eigenvalues", "equilibrium_residual",
                         "modes"]
    assert doc["model"] == "two masses" and doc["degrees_of_freedom"] == 2
    assert doc["real_eigenvalues"] == 0 and doc["equilibrium_residual"] < 1e-6
    stiffness = np.array([[K1 + K2, -K2], [-K2, K2]])
    inv_mass = np.diag([1 / M1, 1 / M2])
    state = np.block([[np.zeros((2, 2)), np.eye(2)],
                      [-inv_mass @ stiffness, -inv_mass @ np.diag([C1, 0.0])]])
    lam = np.sort_complex(scipy.linalg.eigvals(state))
    lam = lam[lam.imag > 0][np.argsort(np.abs(lam[lam.imag > 0]))]
    assert [set(m) for m in doc["modes"]] == [{"frequency_Hz", "damping_ratio", "damped_frequency_Hz",
                                               "label", "shape"}] * 2
    freqs = np.array([m["frequency_Hz"] for m in doc["modes"]])
    assert np.allclose(freqs, np.abs(lam) / (2 * np.pi), rtol=1e-6)
    assert np.allclose([m["damping_ratio"] for m in doc["modes"]], -lam.real / np.abs(lam), rtol=1e-5)
    # a chain's lower mode moves the masses together, the higher one against each other
    assert [m["label"] for m in doc["modes"]] == ["in phase", "out of phase"]
    for m in doc["modes"]:
        assert 0.0 < m["damping_ratio"] < 0.1
        assert abs(m["damped_frequency_Hz"] - m["frequency_Hz"] * np.sqrt(1 - m["damping_ratio"] ** 2)) \
            < 1e-9 * m["frequency_Hz"]
        shape = m["shape"]
        assert list(shape) == ["lower", "upper"]
        assert abs(max(abs(shape[b]["translation"][2]) for b in shape) - 1.0) < 1e-12   # normalised
        assert all(abs(shape[b]["translation"][0]) < 1e-9 for b in shape)


def test_without_label_or_name_they_are_null():
    model = _two_masses()
    doc = modes_document(model, static_equilibrium(model))
    assert doc["model"] is None
    assert [m["label"] for m in doc["modes"]] == [None, None]
