site_name: efn_jax
site_description: Differentiable JAX model of a soft-robot beam actuator driven by a pressurised embedded fluidic network (Gamus et al. 2018).
site_author: efn_jax developers
copyright: Copyright &copy; 2026 efn_jax developers (MIT licence)
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - toc.follow
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo

# The home page is the README (docs/_hooks.py copies it in and points its links into the site).
hooks:
  - docs/_hooks.py
exclude_docs: |
  _hooks.py

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: "¤"
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.details

plugins:
  - search
  - mkdocs-jupyter:
      # The notebooks are executed at every build, so the site shows the figures they draw;
      # a failing cell fails the build. docs/notebooks links to ../notebooks.
      # EFN_DOCS_EXECUTE=false builds the site without running them (a quick preview).
      execute: !ENV [EFN_DOCS_EXECUTE, true]
      include: ["*.ipynb"]
      allow_errors: false
      kernel_name: python3
      include_source: true
      cache: false
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            # The docstrings state types, shapes and units in prose rather than annotations.
            docstring_options:
              warn_missing_types: false
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2

nav:
  - Home: index.md
  - Physics and conventions: physics.md
  - Thick beams and the limits of linear theory: timoshenko.md
  - Scene files and the CLI: scenes.md
  - Calibration data: fit.md
  - Design studies: design-studies.md
  - Scaling sweeps: scaling.md
  - Benchmarks: benchmarks.md
  - Test references: test-references.md
  - Architecture: architecture.md
  - Contributing: contributing.md
  - Notebooks:
      - Paper reproduction: notebooks/01_paper_reproduction.ipynb
      - Layout design: notebooks/02_layout_design.ipynb
      - Speed and accuracy: notebooks/03_speed_accuracy.ipynb
      - Calibration: notebooks/04_calibration.ipynb
  - API reference:
      - Model and parameters: api/model.md
      - Layouts: api/layouts.md
      - Inlets: api/inlets.md
      - Time responses: api/response.md
      - Frequency responses: api/frf.md
      - Modes and pressure: api/modes.md
      - Design: api/design.md
      - Calibration: api/fit.md
      - Several networks: api/networks.md
      - Scenes from Python: api/scenes.md
      - Figures: api/plots.md
