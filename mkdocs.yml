site_name: rehabkit
site_description: Analysis, synthesis, control and simulation of rehabilitation and assistive robots
docs_dir: docs

theme:
  name: material
  font: false  # no fonts from a CDN: the site works offline
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy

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
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_signature: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            show_root_heading: true
            show_root_full_path: true
            show_submodules: false
            members_order: source
            filters: public
            merge_init_into_class: true
            heading_level: 2

nav:
  - Home: index.md
  - How rehabkit is put together: architecture.md
  - Ankle robot:
      - Kinematics: ankle-kinematics.md
      - Statics, actuators, control, therapy: therapy.md
      - Safety and stops: safety.md
      - Device protocol: protocol.md
      - Simulated device: devices.md
  - Biped gait simulator: biped.md
  - Multibody co-simulation: multibody.md
  - Shoulder prosthesis: shoulder.md
  - Console: console.md
  - Patients and records: records.md
  - Design studies: studies.md
  - Simulated patients and assessment: assessment.md
  - Input limits and errors: limits.md
  - Corrections of the theses: deviations.md
  - API reference:
      - reference/index.md
      - rehabkit.core: reference/core.md
      - rehabkit.sim: reference/sim.md
      - rehabkit.control: reference/control.md
      - rehabkit.actuators: reference/actuators.md
      - rehabkit.sensors: reference/sensors.md
      - rehabkit.trajectories: reference/trajectories.md
      - rehabkit.patient: reference/patient.md
      - rehabkit.mechanisms.ankle: reference/mechanisms.ankle.md
      - rehabkit.mechanisms.biped: reference/mechanisms.biped.md
      - rehabkit.mechanisms.shoulder: reference/mechanisms.shoulder.md
      - rehabkit.multibody: reference/multibody.md
      - rehabkit.viz: reference/viz.md
      - rehabkit.records: reference/records.md
      - rehabkit.studies: reference/studies.md
      - rehabkit.reports: reference/reports.md
      - rehabkit.io: reference/io.md
      - rehabkit.errors: reference/errors.md
