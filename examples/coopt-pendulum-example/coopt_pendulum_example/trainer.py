"""The controller trainer: the cross-entropy method over a small design-conditioned policy."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from coopt_core import Controller, ControllerTrainer, Design, RunContext, TrainResult


class LinearFeaturePolicy(Controller):
    """``u = tanh(W · φ(obs, design))`` with quadratic features, conditioned on the design features."""

    def __init__(self, obs_dim: int, design_dim: int) -> None:
        super().__init__(obs_dim=obs_dim, design_dim=design_dim)
        self.num_features = 2 * obs_dim + obs_dim * design_dim + design_dim + 1
        self.weights = torch.nn.Parameter(torch.zeros(self.num_features))

    @staticmethod
    def featurize(obs: np.ndarray, design: np.ndarray) -> np.ndarray:
        """Features: obs, obs², obs × design, design, bias (batched over rows)."""
        cross = (obs[:, :, None] * design[:, None, :]).reshape(len(obs), -1)
        return np.concatenate([obs, obs**2, cross, design, np.ones((len(obs), 1))], axis=1)

    def act(self, obs: np.ndarray, design: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
        """Actions in [-1, 1], one per row; ``weights`` (rows of candidates) override the parameters."""
        w = self.weights.detach().numpy() if weights is None else weights
        return np.tanh(np.sum(self.featurize(obs, design) * w, axis=-1, keepdims=True))


class CrossEntropyTrainer(ControllerTrainer):
    """Gradient-free policy search: sample weight vectors, keep the elite, refit a Gaussian.

    Every candidate runs one episode on every design of the batch, so the controller is trained for
    the whole design distribution at once.

    Args:
        population: Candidates per generation.
        elite_fraction: Fraction kept to refit the search distribution.
        init_std: Initial standard deviation of the weights.
    """

    def __init__(self, population: int = 16, elite_fraction: float = 0.25, init_std: float = 1.0) -> None:
        self.population, self.elite_fraction, self.init_std = population, elite_fraction, init_std

    def _setup(self, ctx: RunContext) -> None:
        probe = ctx.simulator.make_env(ctx.space, ctx.space.default(), ctx.task)  # type: ignore[attr-defined]
        obs_dim = int(np.prod(probe.observation_space.shape))
        self.controller = LinearFeaturePolicy(obs_dim, ctx.space.feature_dim)
        self.std = np.full(self.controller.num_features, self.init_std)

    def _rollout(self, designs: list[Design], weights: np.ndarray, seed: int) -> tuple[np.ndarray, int]:
        """Returns of each weight row on each design: shape (len(weights), len(designs))."""
        ctx = self.ctx
        pairs = [(w, d) for w in weights for d in designs]
        batch = ctx.simulator.make_batch(ctx.space, [d for _, d in pairs], ctx.task, seed)  # type: ignore[attr-defined]
        obs = batch.reset(seed)
        w = np.stack([p[0] for p in pairs])
        returns = np.zeros(len(pairs))
        done = np.zeros(len(pairs), dtype=bool)
        steps = 0
        while not done.all():
            step = batch.step(self.controller.act(obs[:, :3], batch.features, w))
            steps += int((~done).sum())
            for ep in step.episodes:
                if not done[ep.index]:
                    returns[ep.index], done[ep.index] = ep.ret, True
            obs = step.obs
        batch.close()
        return returns.reshape(len(weights), len(designs)), steps

    def _train(self, designs: list[Design], env_steps: int) -> TrainResult:
        mean = self.controller.weights.detach().numpy().astype(np.float64)
        total, per_design, generations = 0, [], 0
        while total < env_steps:
            noise = self.ctx.np_rng.standard_normal((self.population, mean.size))
            cands = np.vstack([mean, mean + noise * self.std])
            returns, steps = self._rollout(designs, cands, self.ctx.next_seed())
            total += steps
            score = returns.mean(axis=1)
            elite = cands[np.argsort(-score)[: max(2, int(self.elite_fraction * len(cands)))]]
            mean, self.std = elite.mean(axis=0), elite.std(axis=0) + 0.02
            per_design.append(returns[0])
            generations += 1
        self.controller.weights.data = torch.as_tensor(mean, dtype=torch.float32)
        return TrainResult(np.asarray(per_design[-1]), total, metrics={"cem_std": float(self.std.mean()),
                                                                       "generations": generations})

    def _evaluate(self, design: Design, episodes: int, seed: int) -> float:
        w = self.controller.weights.detach().numpy()[None, :]
        returns, _ = self._rollout([design] * episodes, w, seed)
        return float(returns.mean())

    def state_dict(self) -> dict[str, Any]:
        return {"weights": self.controller.weights.detach().clone(), "std": torch.as_tensor(self.std)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.controller.weights.data = state["weights"].clone()
        self.std = state["std"].numpy().astype(np.float64)
