"""Library figures draw on Figure objects of their own: the caller's matplotlib backend is left alone."""

import matplotlib

from lyap_rl import FixedSACConfig, TrainConfig, Trainer


def test_a_training_run_leaves_the_backend_as_it_was(tmp_path):
    before = matplotlib.get_backend()
    matplotlib.use("svg")  # any backend but Agg: a notebook's inline backend must survive a run the same way
    try:
        cfg = FixedSACConfig(hidden=(16, 16), batch_size=32, k_init=20)
        Trainer("sac", "point_mass", tmp_path / "run", cfg,
                TrainConfig(steps=300, eval_every=100, eval_episodes=1, progress=False)).run()
        assert matplotlib.get_backend() == "svg"
        assert (tmp_path / "run" / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    finally:
        matplotlib.use(before)
