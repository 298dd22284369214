"""lyap-rl export --format onnx: onnxruntime, with neither torch nor lyap_rl in the loop, answers what
Policy.predict answers, on 1,000 observations per algorithm and kind of environment."""

import numpy as np
import pytest

from lyap_rl import TrainConfig, Trainer, load_policy
from lyap_rl.cli import main
from lyap_rl.config import default_algo_config
from lyap_rl.export import export_onnx, export_torchscript

ort = pytest.importorskip("onnxruntime")

CASES = [("moseac", "gym:Pendulum-v1", {"d_max": 0.25}, {}),  # a wrapped env: the controls rescaled to its bounds
         ("sac", "gym:Pendulum-v1", {}, {"fixed_rate_hz": 20.0}),  # a fixed rate: the duration is the period
         ("seac", "point_mass", {}, {}),  # a registered env
         ("seac", "dmc:cartpole-balance", {"d_max": 0.1, "time_limit": 1.0}, {})]  # a dm_control task


@pytest.mark.parametrize("algo, env, env_kwargs, algo_kwargs", CASES, ids=lambda c: str(c))
def test_onnxruntime_reproduces_predict(tmp_path, algo, env, env_kwargs, algo_kwargs):
    cfg = default_algo_config(algo, env, k_init=40, batch_size=16, hidden=(32, 32), **algo_kwargs)
    run = tmp_path / "run"
    Trainer(algo, env, run, cfg, TrainConfig(steps=80, eval_every=0, eval_episodes=1, progress=False),
            env_kwargs=env_kwargs).run()
    path = export_onnx(run, tmp_path / "onnx")
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    with load_policy(run) as policy:
        dim = policy._obs_dim
        obs = (np.random.default_rng(0).normal(size=(1000, dim)) * 2.0).astype(np.float32)
        control, duration = session.run(["control", "duration"], {"obs": obs})
        want = [policy.predict(o) for o in obs]
    np.testing.assert_allclose(control, np.stack([c for c, _ in want]), atol=1e-5, rtol=0)
    np.testing.assert_allclose(duration, np.array([d for _, d in want]), atol=1e-9, rtol=0)
    assert len(set(np.round(duration, 9))) > 1 or algo == "sac"  # the elastic holds vary over the observations
    # TorchScript: the same computation, loaded by torch alone
    import torch

    scripted = torch.jit.load(str(export_torchscript(run, tmp_path / "ts")))
    with torch.no_grad():
        c_ts, d_ts = scripted(torch.as_tensor(obs))
    np.testing.assert_allclose(c_ts.numpy(), np.stack([c for c, _ in want]), atol=1e-5, rtol=0)
    np.testing.assert_allclose(d_ts.numpy(), np.array([d for _, d in want]), atol=1e-9, rtol=0)


def test_ctco_is_refused_in_one_line_and_the_cli_writes_the_file(tmp_path, capsys):
    run = tmp_path / "ctco"
    Trainer("ctco", "point_mass", run, default_algo_config("ctco", "point_mass", k_init=10, batch_size=16,
                                                         hidden=(16, 16)),
            TrainConfig(steps=20, eval_every=0, eval_episodes=1, progress=False)).run()
    assert main(["export", str(run), "--format", "onnx", "--out", str(tmp_path / "x")]) == 2
    assert "CTCO's option varies within its hold" in capsys.readouterr().err
    sac = tmp_path / "sac"
    Trainer("sac", "point_mass", sac, default_algo_config("sac", "point_mass", k_init=10, batch_size=16,
                                                        hidden=(16, 16)),
            TrainConfig(steps=20, eval_every=0, eval_episodes=1, progress=False)).run()
    assert main(["export", str(sac), "--format", "onnx", "--out", str(tmp_path / "y")]) == 0
    assert (tmp_path / "y" / "policy.onnx").is_file()
