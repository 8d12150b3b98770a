"""Names of a store directory's files and folders (described in `costal.store.store`)."""

HEADER = "campaign.json"
MANIFEST = "manifest.json"
RUNS = "runs"
GRIDS = "surfaces"
REPORT = "report"
RENDER = "render"
INDEX = ".costal-files.json"
"""The index a report or render folder keeps of the files costal wrote there."""
KINDS = ("campaign", "run")
"""What wrote a store: ``costal campaign`` or ``costal run``."""
