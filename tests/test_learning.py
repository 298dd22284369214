"""Fast learning test: the trained policy clearly beats a random one on the point mass."""

import numpy as np
import pytest

from lyap_rl import FixedSACConfig, MOSEACConfig, Trainer, TrainConfig
from lyap_rl.config import default_algo_config
from lyap_rl.evaluate import evaluate
from lyap_rl.train import make_algo_env


def _random_return(env, episodes, seed):
    rng = np.random.default_rng(seed)
    rets = []
    for j in range(episodes):
        env.reset(seed=seed + j)
        done, ret = False, 0.0
        while not done:
            _, r, term, trunc, _ = env.step(rng.uniform(env.action_space.low, env.action_space.high))
            ret += r
            done = term or trunc
        rets.append(ret)
    return float(np.mean(rets))


@pytest.mark.slow
@pytest.mark.parametrize("algo, cfg, steps", [
    ("moseac", MOSEACConfig(k_init=500, eps_coef=0.02), 3500),
    ("sac", FixedSACConfig(k_init=500, fixed_rate_hz=10.0), 4000),
    ("ctco", default_algo_config("ctco", "point_mass", k_init=500), 4000),
])
def test_trained_policy_beats_random(tmp_path, algo, cfg, steps):
    tr = Trainer(algo, "point_mass", tmp_path, cfg, TrainConfig(steps=steps, eval_every=0, eval_episodes=10, progress=False))
    res = tr.run()
    env = make_algo_env(algo, "point_mass", cfg)  # the algorithm's own view: fixed rate, options
    rand = _random_return(env, 20, 100)
    trained = evaluate(tr.agent, env, 20, seed=100).summary()
    # success pays 10; a random policy essentially never stops on the target
    assert trained["mean_return"] > rand + 3.0, (trained, rand)
    assert trained["success_rate"] >= 0.8
    assert res.updates > 0
