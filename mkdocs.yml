site_name: finray_rs
site_description: Co-rotational beam models of Fin-Ray fingers, computed in Rust, driven from Python
docs_dir: docs
site_dir: site
strict: true
nav:
  - Home: index.md
  - Scenes and conventions: scenes.md
  - API reference: api.md
  - Design: design.md
  - Contact: contact.md
  - Force sensing through contact: contact_sensing.md
  - Grasping: grasp.md
  - Calibration: calibration.md
  - Accuracy: accuracy.md
  - Design optimization: optimization.md
  - Export and CAD: export.md
  - Validation: validation.md
  - Validation at every point: validation_points.md
  - Contact against the continuum: validation_contact.md
  - Benchmarks: benchmarks/bench.md
not_in_nav: |
  benchmarks/profile.md
  benchmarks/contact.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: google
            docstring_options:
              warn_missing_types: false
              warn_unknown_params: false
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
