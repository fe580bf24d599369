# API reference and guides: `make docs` builds them into site/ with --strict, so a page that
# names a module that does not exist, or a broken link, fails the build (and CI).
site_name: antislip
site_description: Adaptive critic (DHP) anti-slip velocity control of a wheeled robot, after Lin, Chang and Yang
docs_dir: docs
site_dir: site
strict: true

# docs/ also holds the scripts that regenerate the study pages; they are not pages.
exclude_docs: |
  *.py
  __pycache__/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - toc.follow
    - content.code.copy

markdown_extensions:
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            scoped_crossrefs: true
            relative_crossrefs: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn

nav:
  - Home: index.md
  - Guides:
      - Paper to code: paper-mapping.md
      - Reading decisions: reading-decisions.md
      - The tyre model: tyre-model.md
      - Learning rates: learning-rates.md
      - Baselines and tracking: baselines.md
      - Adding a velocity controller: controllers.md
      - Faults: faults.md
      - What is trusted: security.md
      - Limits of the inputs: limits.md
      - Benchmark suite: suite.md
      - The adaptive critic, paper and deploy: adaptive-critic.md
      - The deploy critic's studies: adaptive-critic-study.md
      - The slip-aware critic's study: slip-critic-study.md
      - Long learning runs: long-runs.md
      - Exporting to C and ONNX: export.md
      - Gymnasium environments: gymnasium.md
      - Model-free RL against the adaptive critic: model-free.md
      - Studies on Dask: distributed.md
      - Bring your robot, its logs: robot-logs.md
      - Performance of one step: performance.md
  - API reference:
      - api/index.md
      - Helpers: api/helpers.md
      - Model: api/model.md
      - Control: api/control.md
      - Loops: api/loops.md
      - Config: api/config.md
      - Experiments: api/experiments.md
      - Writers: api/writers.md
      - App: api/app.md
      - Environments: api/envs.md
      - Compatibility paths: api/compat.md
