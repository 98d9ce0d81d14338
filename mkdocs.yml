# The documentation site: the hand-written guide in docs/ and an API reference
# generated from the docstrings (docs/_hooks/reference.py). Build with `make docs`.
site_name: flexteleop
site_description: Force-feedback teleoperation of flexible surgical robots
docs_dir: docs
strict: true
# A guide page missing from the nav, or a broken link, fails the build.
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
hooks:
  - docs/_hooks/reference.py
exclude_docs: |
  _hooks/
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
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
nav:
  - Home: index.md
  - Guide:
      - Conventions (units, signs, shapes): conventions.md
      - Architecture: architecture.md
      - 1-DOF teleoperator: teleop-1dof.md
      - 1-DOF controllers: controllers-1dof.md
      - 1-DOF analysis: analysis-1dof.md
      - Cosserat rod: rod.md
      - Tube-pair kinematics: ctr-kinematics.md
      - N-tube torsional model: tubes.md
      - Tube-pair teleoperation: ctr-teleop.md
      - 5-DOF teleoperation: ctr5-teleop.md
      - Scenario files: scenarios.md
      - Campaigns: campaigns.md
      - Devices and serving: devices.md
      - Outputs: outputs.md
      - Mutation testing: mutation-testing.md
      - Reading notes on the paper: reading-notes.md
  - API reference:
      - flexteleop: reference/flexteleop.md
      - 1-DOF: reference/flexteleop.onedof.md
      - 1-DOF controllers: reference/flexteleop.onedof.controllers.md
      - 1-DOF analysis: reference/flexteleop.onedof.analysis.md
      - Tube pair teleoperator: reference/flexteleop.ctr.md
      - Tube pair controllers: reference/flexteleop.ctr.controllers.md
      - 5-DOF controllers: reference/flexteleop.ctr5.controllers.md
      - Spatial controllers (shared): reference/flexteleop.spatial.controllers.md
      - Cosserat rod: reference/flexteleop.mechanics.rod.md
      - Tube pair model: reference/flexteleop.mechanics.tubes.pair.md
      - Torsional model: reference/flexteleop.mechanics.tubes.torsional.md
      - Runtime: reference/flexteleop.runtime.md
      - Campaigns: reference/flexteleop.campaigns.md
      - Scenarios: reference/flexteleop.scenarios.md
      - Files: reference/flexteleop.files.md
      - Figures: reference/flexteleop.figures.md
      - Benchmarks: reference/flexteleop.bench.md
