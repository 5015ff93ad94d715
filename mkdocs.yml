site_name: camcoord_rs
site_description: Coordinate pan/tilt cameras to keep many moving objects observed
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - content.code.copy
    - navigation.sections
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            members_order: source
            merge_init_into_class: true
nav:
  - Home: index.md
  - User guide: guide.md
  - The method: method.md
  - How a cycle flows: architecture.md
  - Tracking capacity: tracking.md
  - Sweeps on a cluster: sweeps.md
  - Performance: performance.md
  - Robustness: robustness.md
  - Driving real heads: heads.md
  - Stone Soup: stonesoup.md
  - The paper's experiment: paper-reproduction.md
  - API reference:
      - Planning: reference/planning.md
      - Settings: reference/settings.md
      - Tracking and geometry: reference/tracking.md
      - The improved mode: reference/improved.md
      - Experiments: reference/experiments.md
validation:
  anchors: warn
  unrecognized_links: warn
