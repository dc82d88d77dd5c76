site_name: sphbench
site_description: Validation and benchmark suite for SPH fluid solvers
docs_dir: docs
site_dir: build/docs   # not site/: `sphbench publish --out site` writes there, and mkdocs cleans its folder
strict: true
exclude_docs: |
  hooks/
hooks:
  - docs/hooks/case_pages.py
theme:
  name: material
  font: false          # no Google Fonts: the build and the site need no network
  features:
    - navigation.sections
    - navigation.indexes   # cases/index.md is the Cases section's own page
    - navigation.top
    - content.code.copy
plugins:
  - search
markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - User guide:
      - Running a case: user-guide/running.md
      - Case files: user-guide/case-files.md
      - Gates and exit statuses: user-guide/gates.md
      - Series gates: user-guide/series-gates.md
      - Sweeps: user-guide/sweeps.md
      - Scoreboard: user-guide/scoreboard.md
      - Stability maps: user-guide/stability.md
      - Reports, sites, serving: user-guide/reports.md
      - History and compare: user-guide/history.md
      - The results service: user-guide/service.md
      - Dask: user-guide/dask.md
  - Solvers:
      - The solver contract: solvers.md
      - Any language: any-language.md
      - Peer solvers: peers.md
  - Cases:
      - cases/index.md
  - Conventions: conventions.md
  - Reference data: reference-data.md
  - Known results: known-results.md
  - Scoreboard: scoreboard.md
  - Impact loads: impact-loads.md
  - Performance: performance.md
  - Reproducibility: reproducibility.md
  - Measurement log: measurements.md
  - Development: development.md
