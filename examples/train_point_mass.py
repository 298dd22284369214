"""Train MOSEAC and 10 Hz SAC on the point mass and compare energy (decisions) per success.

Run: ``python examples/train_point_mass.py`` (about a minute on 2 cores).
"""

from lyap_rl import FixedSACConfig, MOSEACConfig, Trainer, TrainConfig


def main() -> None:
    runs = {
        "moseac": MOSEACConfig(k_init=500, eps_coef=0.02),
        "sac": FixedSACConfig(k_init=500, fixed_rate_hz=10.0),
    }
    for algo, cfg in runs.items():
        res = Trainer(algo, "point_mass", f"runs/point_mass_{algo}", cfg,
                      TrainConfig(steps=4000, eval_every=0, eval_episodes=20, progress=False)).run()
        s = res.final_eval.summary()
        print(f"{algo:7s} success {s['success_rate']:.0%}  decisions per success {s['energy_per_success']:.1f}  "
              f"time {s['time_per_success']:.2f} s  ({res.decisions_per_s:.0f} decisions/s)")


if __name__ == "__main__":
    main()
