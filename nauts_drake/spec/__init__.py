"""The spec floor: diagram YAML loading, `--set` overrides, the schema check and the block registry.

- `registry`: the passive block registry (a config registers when its module is imported).
- `yaml_document`: reading a YAML document, overrides, the schema check (file:line:field).
- `checks`: the range checks each config declares beside its fields (`Problems()`), collected.
- one spec module per family: `world` (terrain, scenario), `sensors` (and the observation),
  `estimation`, `controllers` (GoToGoal, NAUTS, utility blocks), `baselines`, `demonstrators`,
  `run` (driver, failures, logging, recording).
- `diagram`: `DiagramSpec`, the families composed; `LoadDiagramSpec`.

Nothing here imports a Drake system or a family's builder (docs/architecture.md).
"""
