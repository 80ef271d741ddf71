# The docs site: make docs (mkdocs build --strict, as tests/test_docs_site.py in CI) or mkdocs serve; needs pip install "m2r_gym[docs]".
site_name: m2r_gym
site_description: Gymnasium environments, generated dynamics and adaptive control for the M2rBot modular robot
docs_dir: docs
hooks: [docs/hooks.py]  # BENCHMARKS.md as a page (docs/hooks.py)
exclude_docs: |
  /hooks.py
  /layers.py
not_in_nav: /figures/  # generated tables, linked from the pages
validation:  # --strict fails on warnings: broken links and anchors, links that leave the docs
  links: {not_found: warn, absolute_links: warn, unrecognized_links: warn, anchors: warn}
site_dir: site
theme:
  name: material
  features: [navigation.sections, content.code.copy]
markdown_extensions:
  - tables
  - admonition
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            extensions: [docs/hooks.py:RestToMarkdown]  # the docstrings' reST in markdown
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
nav:
  - Home: index.md
  - Architecture: architecture.md
  - Install: install.md
  - Assemblies: assemblies.md
  - Dynamics: dynamics.md
  - Environments: envs.md
  - The paper's experiments: paper.md
  - Tuning: tuning.md
  - Results: results.md
  - Benchmark card: benchmark.md
  - Locomotion: locomotion.md
  - Expert library: experts.md
  - Policies: policies.md
  - Scaling: scaling.md
  - RLlib: rllib.md
  - MuJoCo Warp: warp.md
  - RL Zoo: zoo.md
  - Reliability: reliability.md
  - Benchmarks: BENCHMARKS.md
  - API reference:
      - m2r_gym: api/m2r_gym.md
      - m2r_gym.dynamics: api/dynamics.md
      - m2r_gym.control: api/control.md
      - m2r_gym.envs: api/envs.md
      - m2r_gym.learning: api/learning.md
      - m2r_gym.search: api/search.md
      - m2r_gym.evaluation: api/evaluation.md
      - m2r_gym.experiments: api/experiments.md
      - m2r_gym.policies: api/policies.md
