"""The bundled samples (data_samples/): every format of a sample loads to the same SweepLog,
and its truth file is a parameter file of the model that made it."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rigid.io import load_sweep
from rigid.model import get_preset, modes
from rigid.model.paramfile import read_params

SAMPLES = Path(__file__).resolve().parents[2] / "data_samples"
STEMS = sorted({p.name.split(".")[0] for p in SAMPLES.glob("*.csv.gz")})


def test_samples_exist_and_folder_is_small():
    assert len(STEMS) >= 4
    total = sum(p.stat().st_size for p in SAMPLES.iterdir())
    assert total < 15e6


@pytest.mark.parametrize("stem", STEMS)
def test_every_format_loads_the_same(stem):
    csv = load_sweep(SAMPLES / f"{stem}.csv.gz")
    mcap = load_sweep(SAMPLES / f"{stem}.mcap")
    pd.testing.assert_frame_equal(csv.data, mcap.data, check_exact=True)
    assert csv.rig == mcap.rig
    assert csv.dof == 2 and csv.n_samples > 10_000
    truth = read_params(SAMPLES / f"{stem}.truth.toml")
    assert truth == get_preset("plant")
    assert ("noflows" in stem) == (not csv.has_flows)
    np.testing.assert_allclose(modes(truth).mechanical[0].freq_hz, 2.499, atol=1e-3)


def test_demo_sample_is_the_6mm_sweep():
    from rigid.cli import demo_sample

    assert demo_sample().read_bytes() == (SAMPLES / "plant_heave_6mm.csv.gz").read_bytes()
