from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from coopt_beacons.evaluation import KNNRegressor
from coopt_beacons.metrics import localization_metrics, per_location_rmse


def test_constant_errors() -> None:
    m = localization_metrics(np.full((3, 40), 0.15))
    assert m["rmse"] == pytest.approx(0.15) and m["worst_rmse"] == pytest.approx(0.15)
    assert m["fail_0.1"] == 1.0 and m["fail_0.2"] == 0.0


def test_one_outlier_per_block() -> None:
    err = np.zeros((2, 40))
    err[:, ::20] = 1.0  # one error of 1 in each block of 20 samples
    err[0, 5] = 0.15
    m = localization_metrics(err)
    assert m["rmse"] == pytest.approx(math.sqrt((4 + 0.0225) / 80))
    assert m["worst_rmse"] == pytest.approx(1.0)  # every block's worst sample is 1
    assert m["fail_0.1"] == pytest.approx(5 / 80) and m["fail_0.2"] == pytest.approx(4 / 80)
    np.testing.assert_allclose(per_location_rmse(err), [math.sqrt((2 + 0.0225) / 40), math.sqrt(2 / 40)])


def test_worst_case_is_the_mean_of_block_maxima() -> None:
    err = np.zeros((1, 40))
    err[0, 3], err[0, 25] = 0.3, 0.4  # block maxima 0.09 and 0.16 (squared)
    assert localization_metrics(err)["worst_rmse"] == pytest.approx(math.sqrt((0.09 + 0.16) / 2))


def test_samples_must_fill_blocks() -> None:
    with pytest.raises(ValueError):
        localization_metrics(np.zeros((2, 30)))


def test_knn_on_synthetic_database() -> None:
    # signals equal to the locations: 1-NN finds the exact entry, k-NN averages the k nearest
    locs = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [5.0, 5.0]])
    knn = KNNRegressor(locs.clone(), locs, features="raw")
    preds = knn.predict_all(torch.tensor([[0.1, 0.0], [4.9, 5.2]]), ks=[1, 3])
    torch.testing.assert_close(preds[1], torch.tensor([[0.0, 0.0], [5.0, 5.0]]))
    torch.testing.assert_close(preds[3][0], torch.tensor([1 / 3, 1 / 3]))
