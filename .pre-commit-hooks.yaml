# pre-commit hooks for `.task` programs. In a project's .pre-commit-config.yaml:
#   - repo: <this repository's URL>
#     rev: <a tag or commit>
#     hooks: [{id: rtask-fmt}, {id: rtask-check}, {id: rtask-lint}]
- id: rtask-fmt
  name: rtask fmt (rewrite .task programs in canonical form)
  description: Rewrites each staged .task program in canonical form; fails when it changed one.
  entry: rtask fmt
  language: python
  files: \.task$
- id: rtask-check
  name: rtask check (parse and type-check .task programs)
  description: Fails on syntax, type and unit errors, with file:line:col diagnostics.
  entry: rtask check
  language: python
  files: \.task$
- id: rtask-lint
  name: rtask lint (check .task programs against the bundled robot and scene)
  description: Fails on lint errors (walls, reach, table, bounds, implausible units).
  entry: rtask lint
  language: python
  files: \.task$
