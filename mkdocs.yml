site_name: derive
site_description: Closed-form kinematics of serial robot arms, derived with sympy, emitted as NumPy and C99
docs_dir: docs
strict: true
nav:
  - Home: index.md
  - User guide:
      - Install: install.md
      - Robot files: robot-files.md
      - Formulations: formulations.md
      - Generated interface: generated-interface.md
      - Inverse kinematics: inverse-kinematics.md
      - Commands: commands.md
      - Examples: examples.md
  - API reference:
      - derive: reference/api.md
      - Robot model: reference/robot.md
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
