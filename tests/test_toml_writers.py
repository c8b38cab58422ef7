"""Every ``to_toml`` writes valid TOML that reads back to the same object, whatever its name holds.

The names are the hostile ones a user may type: quotes, newlines, backslashes, control characters, TOML
syntax, non-Latin scripts. The numbers keep their shortest decimal form (``30.0``, not ``29.999999999999996``).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, load_ankle
from rehabkit.mechanisms.biped.model import BipedModel, load_biped
from rehabkit.mechanisms.shoulder.geometry import ShoulderGeometry, load_shoulder
from rehabkit.trajectories.therapy import Movement, TherapyProgramme

HOSTILE = ['left "ankle"\nweek 2', "back\\slash\\", "\"\"\"", "'''", "tab\there", "bell\x07\x00nul", "del\x7f",
           "name = \"x\"\n[lengths]\nb_mm = 1", "# not a comment", "Überprüfung 足首 🦶", "\r\n", "\u2028\u2029",
           "\ufeffbom", " ", ""]  # fmt: skip
NAMES = st.one_of(st.sampled_from(HOSTILE), st.text(max_size=40))
SETTINGS = settings(max_examples=60, deadline=None, derandomize=True)


@SETTINGS
@given(name=NAMES, positive=st.floats(1.0, 40.0), negative=st.floats(0.0, 25.0), rate=st.floats(1.0, 10.0),
       pause=st.floats(0.0, 5.0))  # fmt: skip
def test_programme_round_trip(name, positive, negative, rate, pause):
    mv = Movement("flexion-extension", math.radians(positive), math.radians(negative))
    prog = TherapyProgramme(mode=1, movements=(mv, Movement("inversion-eversion", math.radians(10.0))),
                            repetitions=2, rate=rate, pause=pause, name=name)  # fmt: skip
    text = prog.to_toml()
    assert TherapyProgramme.from_mapping(tomllib.loads(text)) == prog
    assert "positive_deg = 10.0" in text  # a whole number of degrees is written as one


def test_programme_in_whole_degrees_keeps_its_text():
    mv = Movement("flexion-extension", math.radians(30.0), math.radians(20.0))
    text = TherapyProgramme(mode=1, movements=(mv,), repetitions=3, rate=5.0, name='a "b"\nc').to_toml()
    assert text.splitlines()[0] == 'name = "a \\"b\\"\\nc"'
    assert "positive_deg = 30.0\nnegative_deg = 20.0\n" in text


@SETTINGS
@given(name=NAMES, scale=st.floats(0.99, 1.01))
def test_ankle_geometry_round_trip(name, scale):
    g = dataclasses.replace(load_ankle("prototype"), name=name, b=load_ankle("prototype").b * scale)
    back = AnkleGeometry.from_mapping(tomllib.loads(g.to_toml()))
    assert back.name == name and back.range_of_motion == g.range_of_motion
    for key in ("b", "c", "d1", "d2", "e12", "e13", "e23"):
        assert getattr(back, key) == getattr(g, key), key  # exactly: the shortest decimal reads back the same


@SETTINGS
@given(name=NAMES.filter(str.strip), which=st.sampled_from(["thesis-static-1", "thesis-static-3",
                                                             "thesis-kinematic-2"]))  # fmt: skip
def test_shoulder_geometry_round_trip(name, which):
    """(A shoulder geometry file needs a non-blank name: the loader refuses one of spaces only.)"""
    g = dataclasses.replace(load_shoulder(which), name=name)
    text = g.to_toml()
    back = ShoulderGeometry.from_mapping(tomllib.loads(text))
    assert back.name == name and back.ratios == g.ratios
    for key in ("a0", "b1", "d1", "e1"):
        np.testing.assert_allclose(getattr(back, key), getattr(g, key), rtol=0, atol=1e-15)  # the renormalisation
    assert text.startswith("# A shoulder-prosthesis geometry") and "\n[axes]\n# Unit vectors" in text


@SETTINGS
@given(name=NAMES, description=NAMES, shank=st.floats(0.9, 1.1))
def test_biped_model_round_trip(name, description, shank):
    m = load_biped()
    left = dataclasses.replace(m.left, shank=dataclasses.replace(m.left.shank, mass=m.left.shank.mass * shank))
    model = dataclasses.replace(m, name=name, description=description, left=left)
    text = model.to_toml()
    back = BipedModel.from_mapping(tomllib.loads(text))
    assert (back.name, back.description) == (name, description)
    assert back.right == model.right and back.left == model.left and back.limits == model.limits
    assert back.gravity == model.gravity and back.pelvis_mass == model.pelvis_mass
    assert ("[left.shank]" in text) == (shank != 1.0)
