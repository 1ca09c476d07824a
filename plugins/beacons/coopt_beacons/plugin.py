"""Hook implementations: the components of the beacons plugin."""

from __future__ import annotations

from coopt_beacons.algorithms import EndToEnd, FixedAllocation, KNNBaseline
from coopt_beacons.network import InferenceNet
from coopt_beacons.propagation import LocalizationTask, RFPropagation
from coopt_beacons.relaxation import SoftmaxRelaxation
from coopt_beacons.space import BeaconGridSpace
from coopt_core.hookspecs import Register, hookimpl

DEFAULTS = {
    "sim": "rf_propagation",
    "task": "localization",
    "algorithm": "end_to_end",
    "distribution": "softmax_relaxation",
    "controller": "inference_net",
}


@hookimpl
def register_design_spaces(register: Register) -> None:
    register(BeaconGridSpace, name="beacon_grid",
             description="Beacon placement and channel allocation on a floor plan's candidate grid (chapter 2).",
             defaults=DEFAULTS)


@hookimpl
def register_simulators(register: Register) -> None:
    register(RFPropagation, name="rf_propagation",
             description="Differentiable RF signal model: distance and wall attenuation, phases, noise (eq. 2.4-2.5).",
             defaults={k: v for k, v in DEFAULTS.items() if k != "sim"})


@hookimpl
def register_tasks(register: Register) -> None:
    register(LocalizationTask, name="localization",
             description="Estimate the receiver location from beacon signals; holds the paper's test protocol.")


@hookimpl
def register_controllers(register: Register) -> None:
    register(InferenceNet, name="inference_net",
             description="Localization network: blocks of FC + batch-norm + ReLU with max-pooling over groups of 4.")


@hookimpl
def register_distributions(register: Register) -> None:
    register(SoftmaxRelaxation, name="softmax_relaxation",
             description="Relaxed beacon assignments softmax(alpha w), annealed to the hard argmax.")


@hookimpl
def register_algorithms(register: Register) -> None:
    register(EndToEnd, name="end_to_end",
             description="Joint SGD training of beacon allocation and inference network (chapter 2).")
    register(FixedAllocation, name="fixed_allocation",
             description="Baseline: train only the inference network on a fixed (e.g. handcrafted) allocation.")
    register(KNNBaseline, name="knn",
             description="Baseline: kNN inference over a (signal, location) database, best k of 1, 5, 10, 20.")


@hookimpl
def register_config_dirs() -> list[str]:
    return ["pkg://coopt_beacons.conf"]
