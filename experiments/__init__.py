"""experiments: campaigns of Algorithm 1 (surfaces x policies x trials), their store and reports.

Vocabulary (after Ax's ``benchmark``): a *replication* or *run* is one policy on one surface with
one trial's seed; a *campaign* is surfaces x policies x trials; a *work unit* is one surface x a
fixed chunk of trials x all policies, run as one lockstep batch. Results are tidy rows saved per
run; tables and figures only read saved results.

Modules, in data-flow order:

- `experiments.config`: `CampaignConfig` (frozen, validated) and its fingerprint;
- `experiments.loading`: campaign TOML files and the shipped presets (``paper``, ``quick``);
- `experiments.preflight`: every surface, the mover and the output checked before any run;
- `experiments.units`: `plan_units` (a pure function of the config) and `run_unit` (worker side);
- `experiments.executors`: in-process, local spawn-context processes, or a Dask cluster;
- `experiments.store`: the campaign directory, a `costal.store.RunStore` (the format `costal run`
  writes too: per-run Parquet files, checksummed sidecars, a typed manifest, one writer at a time);
- `experiments.campaign`: `run_campaign`, resume and refusal logic;
- `experiments.results`, `experiments.tables`, `experiments.figures`, `experiments.report`:
  Tables IV-VI and Figs. 3-9 from the store;
- `experiments.render`: the one renderer of a stored run (``costal render``, ``costal run --video``);
- `experiments.render_hook`: the ``[render]`` request, rendered after a campaign without blocking it;
- `experiments.cli`: ``costal campaign`` and ``costal report`` (also ``python -m experiments``).

Importing this package does no work: the ``costal`` CLI loads `experiments.cli` to list its
subcommands, and heavy imports (torch, pandas, matplotlib, dask) happen in the handlers.
"""
