site_name: gebridge
site_description: MAVLink ground-station bridge for a small quadrotor flying close to the ground indoors
docs_dir: docs
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
validation:
  links:
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
nav:
  - Home: index.md
  - User guide:
      - Commands: commands.md
      - A real drone: real-drone.md
      - Against a real autopilot: real-autopilot.md
      - Real ArduPilot firmware: arducopter-firmware.md
      - Real PX4 firmware: px4-firmware.md
      - Routers, serial lines, radios: links.md
      - Replay: replay.md
      - Diagnoser on real logs: diagnose-real-logs.md
      - Diagnoser, worked example: diagnose-example.md
  - Results:
      - Thesis tables: results-thesis-tables.md
      - Table 5.4 readings: table-5-4.md
      - Control laws: results-control.md
      - Command quality and the smooth law: control-smoothness.md
      - Table pass: results-table-pass.md
      - SLAM: results-slam.md
      - SLAM at real camera sizes: slam-real-sizes.md
      - Simulator: results-simulator.md
      - Diagnoser: results-diagnoser.md
      - Gap-bench cases: diagnose-gapbench.md
      - Diagnoser on real flights: diagnoser-real-flights.md
      - Diagnoser on independent simulators: diagnoser-generators.md
      - Tuning: results-tuning.md
      - Reliability: reliability.md
      - Tests on a busy machine: busy-machine-tests.md
      - GE from optical flow: ge-vision-search.md
  - Design:
      - Architecture: architecture.md
      - Image protocol: image-protocol.md
      - Conformance to real firmware: conformance.md
  - API reference:
      - plugins: api/plugins.md
      - core: api/core.md
      - gcs: api/gcs.md
      - sitl: api/sitl.md
      - simgap: api/simgap.md
      - lab: api/lab.md
