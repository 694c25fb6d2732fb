# The documentation site: `pip install -e '.[docs]'`, then `mkdocs serve` (http://127.0.0.1:8000)
# or `mkdocs build --strict --site-dir /tmp/fsgl-site` (what .ci/run does: any warning fails).
site_name: fsgl
site_description: Importance sampling with Floyd–Steinberg halftoning, an OpenGL renderer for environment lighting
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: false
            members_order: source
            filters: ["!^_"]
            heading_level: 2
nav:
  - Home: index.md
  - User guide:
      - Rendering from the command line and Python: guide/rendering.md
      - Rendering models: guide/models.md
      - Scenes and materials: guide/scenes.md
      - Samplers and the paper: guide/samplers.md
      - Visibility modes: guide/visibility.md
      - Headless OpenGL and GPUs: guide/headless.md
      - The viewer: guide/viewer.md
      - Batch and Ray: guide/batch.md
      - Data sets: guide/datasets.md
      - AOVs, anti-aliasing and data sets: guide/aovs.md
      - Checks and repairs: guide/checks.md
      - Regression testing: guide/testing.md
      - Benchmarks: guide/benchmarks.md
      - Figures: guide/figures.md
  - Reference:
      - Conventions: conventions.md
      - Grid samplers in detail: sampling.md
      - Sampler table: sampler_table.md
      - API:
          - fsgl: api/fsgl.md
          - Batch: api/batch.md
          - Sampler registry: api/registry.md
          - Materials: api/materials.md
      - Source layout: layout.md
  - History:
      - Changelog: changelog.md
      - "What was tried: fs-product": tried/fs-product.md
      - "What was tried: fs-mis": tried/fs-mis.md
      - "What was tried: glossy pixels": tried/glossy.md
