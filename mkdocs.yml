site_name: reactive-dsl
site_description: >-
  State what must hold, not how: a one-instruction task language compiled to a reactive,
  constraint-based QP controller for robot arms.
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
      toggle:
        icon: material/brightness-7
        name: Dark mode
    - scheme: slate
      toggle:
        icon: material/brightness-4
        name: Light mode

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences

validation:
  nav:
    omitted_files: info  # a page not in the nav is still built (add it to the nav)
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - Language:
      - Reference: language.md
      - Editors: editors.md
  - Running:
      - What a run writes: outputs.md
      - Watching a run: viewing.md
      - The case study reproduced: reproduction.md
      - Performance: performance.md
      - Reliability and the soak: reliability.md
      - Embedding in your own loop: embedding.md
      - Many episodes (sweep, Ray): scaling.md
  - Inside:
      - Architecture: architecture.md
      - Controller: control.md
      - Robot and simulator: robot.md
      - Perception: perception.md
