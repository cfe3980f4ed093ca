site_name: leglab
site_description: Design compliant legs for running robots and test their running stability.
docs_dir: docs
site_dir: build/site
strict: true
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - Models and equations: model.md
  - Gait analysis: gaits.md
  - Robustness: robustness.md
  - Controlled hopper: hopper.md
  - Bounding quadruped: quadruped.md
  - Leg designs: designs.md
  - Validation: validation.md
  - Performance: performance.md
  - Developing: developing.md
  - Engine internals: internals.md
  - API reference: api.md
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
            heading_level: 2
            members_order: source
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
