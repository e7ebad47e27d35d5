site_name: tetherdeploy
site_description: Design and verify the deployment of a rotating two-body space tether in orbit
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    scheme: default

extra_css:
  - stylesheets/extra.css

# Not pages: the generators, and the notes that wait to be folded into the site.
exclude_docs: |
  *.py
  _incoming/

hooks:
  - docs/hooks.py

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
            show_submodules: false
            members_order: source
            heading_level: 2

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Commands:
      - commands/index.md
      - scenario: commands/scenario.md
      - design: commands/design.md
      - range: commands/range.md
      - solve: commands/solve.md
      - run: commands/run.md
      - sweep: commands/sweep.md
      - figures: commands/figures.md
      - report: commands/report.md
      - simulate: commands/simulate.md
      - montecarlo: commands/montecarlo.md
      - optimize: commands/optimize.md
      - pareto: commands/pareto.md
      - compare: commands/compare.md
      - export: commands/export.md
  - Scenario reference: scenario.md
  - Guide:
      - Inputs, outputs and exit codes: conventions.md
      - Choosing a law: choosing-a-law.md
      - Cable limits and a cable with mass: cable.md
      - Simulation models, reel and closed loop: simulation.md
      - "Models: capabilities and invariants": models.md
      - Adding a model: adding-a-model.md
      - Orbits: orbits.md
      - Studies, executors and resuming: studies.md
      - Compiled kernels and their cache: compile-cache.md
  - Method: method.md
  - Validation: validation.md
  - API reference: api.md
  - Changelog: changelog.md
