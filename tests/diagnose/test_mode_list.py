"""Mode names for the band regions and the window: the heave mode is the 1st mechanical mode."""

from rigid.diagnose.flags import mode_list


def test_pitch_mode_found_alone_is_never_the_1st_mechanical_mode():
    # a pitch-only log: the heave mode is not determined, the pitch mode is the only one found
    pitch_only = {"mechanical": [{"freq_hz": 5.44, "dof": "pitch"}, {"freq_hz": None, "dof": "heave"}],
                  "integrated": [{"freq_hz": 83.5, "dof": "pitch"}]}
    assert mode_list(pitch_only) == [("2nd mechanical", 5.44), ("1st integrated", 83.5)]
    joint = {"mechanical": [{"freq_hz": 2.5, "dof": "heave"}, {"freq_hz": 5.44, "dof": "pitch"}]}
    assert mode_list(joint) == [("1st mechanical", 2.5), ("2nd mechanical", 5.44)]
