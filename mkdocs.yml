site_name: tetherdyn
site_description: >-
  Deployment/retrieval simulation and control of a tethered subsatellite on an elastic
  continuum tether
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

extra_javascript:
  - javascripts/mathjax.js
  - https://unpkg.com/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true

nav:
  - Home: index.md
  - Model:
      - "Planar model": model.md
      - "Three dimensions (derivation)": model_3d.md
  - Orbit and environment: environment.md
  - Validation:
      - Overview: validation.md
      - "Equilibrium, energy, Fig. 2": validation_equilibrium_energy.md
      - "Table 2": validation_table2.md
      - "Out-of-plane modes": validation_modes_3d.md
      - "Deployment, retrieval, strain models": validation_deploy_retrieve.md
      - "Out-of-plane libration under the law": out_of_plane_study.md
  - Performance: performance.md
  - Scenario files: scenarios.md
  - Control laws: control.md
  - "Control-law study in 3-D": control_study.md
  - "Control under orbital perturbations": perturbations.md
  - "Extending: a force term, a control law": extending.md
  - Sweeps on Dask: sweeps.md
  - API reference: api.md
