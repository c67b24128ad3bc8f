site_name: ecode
site_description: Co-design of robot bodies and controllers (ECoDe) as TorchRL components
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - Command line and configuration: cli.md
  - Your own robot: robots.md
  - Python API: api.md
  - API reference: reference.md
  - Reproducing the paper:
      - results/index.md
      - Table 2: results/table2/index.md
      - Table 3: results/table3/index.md
      - Constrained design: results/constrained_design/index.md
      - Scalability: results/scalability/index.md
      - A found design at work: results/showcase/index.md
      - How the baselines are built: results/baselines.md
      - Rerun plan: results/PLAN.md
  - Performance: performance.md
  - Reliability: reliability.md
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              warn_unknown_params: false   # "a, b (int): ..." documents several parameters at once
              warn_missing_types: false    # the signatures carry the types
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
