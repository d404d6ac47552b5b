site_name: drake_flight
site_description: Control papers for flying and balancing robots as Drake systems
repo_url: https://github.com/drake-flight/drake_flight
strict: true
exclude_docs: |
  generated/
theme:
  name: material
  features: [navigation.sections, content.code.copy]
nav:
  - Overview: index.md
  - Command line and scenarios: cli.md
  - Papers:
      - Tilted multirotor (Michieletto 2020): papers/multirotor.md
      - Flying humanoid (Pucci 2017): papers/flying_humanoid.md
      - Balancing (Nava 2016): papers/balancing.md
  - Your controller in the experiments: controllers.md
  - Robustness: robustness.md
  - Steer a run live: interactive.md
  - From Python and Jupyter: python.md
  - Performance: performance.md
  - Adding a paper: extending.md
  - Development: development.md
  - API reference:
      - Core: api/core.md
      - Humanoids: api/humanoid.md
      - Multirotor: api/multirotor.md
      - Flying humanoid: api/flying_humanoid.md
      - Balancing: api/balancing.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [docs]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
