site_name: lyap_rl
site_description: Variable-time-step reinforcement learning that checks its own mathematics
docs_dir: docs
nav:
  - Home: index.md
  - Using lyap_rl: usage.md
  - Your own task: own-tasks.md
  - Algorithms: algorithms.md
  - The racing testbed: racing.md
  - The comparison: comparison.md
  - Self-triggered control: triggering.md
  - Results:
      - The paper's comparison: results/paper.md
      - Held-out seeds 5-9: results/paper-heldout.md
  - Studies:
      - Training stability: studies/stability.md
      - Per-decision or per-second discount: studies/discount.md
      - bfloat16: studies/bfloat16.md
  - Benchmarks: benchmarks.md
  - Teaching notebooks: notebooks.md
  - Verification: verification.md
markdown_extensions:
  - tables
  - toc:
      permalink: true
