site_name: ridesim
site_description: "Vehicle ride-comfort simulation: a MuJoCo multibody car, ISO 8608 roads, ISO 2631-1 comfort"
docs_dir: docs
site_dir: build/site   # ignored by git
strict: true
# docs/hooks.py generates the tables that come from the code (vehicle keys, command options,
# the module list) at build time
hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py
  __pycache__/

theme:
  name: material
  font: false          # no Google Fonts: the site loads nothing from the network
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - search.highlight
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo
      toggle: {icon: material/weather-night, name: Dark mode}
    - scheme: slate
      primary: indigo
      toggle: {icon: material/weather-sunny, name: Light mode}

extra_css:
  - stylesheets/extra.css

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - md_in_html
  - def_list
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: false
            separate_signature: true
            merge_init_into_class: true

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Commands:
      - commands/index.md
      - run: commands/run.md
      - sweep: commands/sweep.md
      - model: commands/model.md
      - road: commands/road.md
      - linear: commands/linear.md
      - optimize: commands/optimize.md
      - study: commands/study.md
      - report: commands/report.md
      - replay: commands/replay.md
      - tyre-rig: commands/tyre-rig.md
      - dyno: commands/dyno.md
  - User guide:
      - Vehicle files: vehicles.md
      - Roads: roads.md
      - Tyre models: tyres.md
      - Comfort metrics: comfort.md
      - Optimisation and the linear screen: optimisation.md
      - The study reproduction: study.md
      - Reports: reports.md
  - Reference:
      - Python API: api.md
      - Contract: contract.md
      - Validation and performance: validation.md
      - Modelling notes and references: notes.md
  - About:
      - About and contributing: about.md
      - Changelog: changelog.md
