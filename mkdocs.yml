site_name: lyap_rl
site_description: Variable-time-step reinforcement learning that checks its own mathematics
docs_dir: docs
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - Using lyap_rl: usage.md
  - Your own task: own-tasks.md
  - Architecture: architecture.md
  - Algorithms:
      - Overview and defaults: algorithms/index.md
      - MOSEAC: algorithms/moseac.md
      - SEAC: algorithms/seac.md
      - CTCO: algorithms/ctco.md
      - SAC at a fixed rate: algorithms/sac.md
  - The racing testbed: racing.md
  - The comparison: comparison.md
  - Self-triggered control: triggering.md
  - Results:
      - The paper's comparison: results/paper.md
      - Beyond racing, two Gymnasium tasks: results/own-tasks.md
      - Beyond racing, five tasks: results/beyond-standard.md
      - "Five tasks, the first study (racing defaults)": results/beyond.md
      - The baseline against Stable-Baselines3: results/parity.md
  - Studies:
      - Training stability: studies/stability.md
      - Per-decision or per-second discount: studies/discount.md
      - bfloat16: studies/bfloat16.md
  - Benchmarks: benchmarks.md
  - Teaching notebooks:
      - Overview: notebooks.md
      - 1 Elastic time steps: notebooks/01_elastic_time_steps.ipynb
      - 2 The MOSEAC reward and alpha_m: notebooks/02_moseac_reward_and_alpha_m.ipynb
      - 3 Lyapunov candidates: notebooks/03_lyapunov_candidates.ipynb
      - 4 Step sizes: notebooks/04_step_sizes.ipynb
      - 5 Control meets RL: notebooks/05_control_meets_rl.ipynb
      - 6 Train and compare: notebooks/06_train_and_compare.ipynb
      - 7 The algorithms: notebooks/07_algorithms.ipynb
      - 8 Self-triggered control: notebooks/08_self_triggered_control.ipynb
  - Verification: verification.md
  - API reference:
      - Training and deployment: api/training.md
      - Configuration: api/configuration.md
      - Algorithms and rewards: api/algorithms.md
      - Environments: api/environments.md
      - Comparison, inference, verification: api/analysis.md
theme:
  name: material
hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py
plugins:
  - search
  - mkdocs-jupyter:
      execute: false
      include_source: true
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            members_order: source
            show_root_heading: true
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
extra_javascript:
  - javascripts/mathjax-config.js
  - javascripts/mathjax/tex-svg.js
extra_css:
  - stylesheets/extra.css
