"""This distribution's sibling packages under import names that no user module can shadow.

Why: ``python script.py`` puts the script's folder first on `sys.path` (``python -m`` and
``python -c`` the working directory), so a user's own ``models.py`` or ``experiments.py`` there
is found before our ``models/`` or ``experiments/`` package. Only one module can be
``sys.modules["models"]``, and a user's ``import models`` must keep giving *their* module, so
costal's code (and `experiments`' imports of its lower layers) name our packages
``costal._dist.models``, ``costal._dist.rover_sim`` and ``costal._dist.experiments``. A finder,
installed on `sys.meta_path` the first time this module is imported, resolves those names only:

- when the top-level name resolves to this distribution's folder (the usual case, and always in
  this repository's tests), ``costal._dist.models.X`` *is* the module ``models.X``: one module
  object under two names, so classes compare equal whichever name imported them, and pickles
  name the public modules;
- when it resolves elsewhere (a user's module of that name, imported or merely on the path), the
  package is loaded from this distribution's folder under the private name only. Inside
  `models`, `rover_sim` and `experiments`, modules import each other relatively, so that copy
  never touches the user's module.

The choice is made once per name and process, and is the same in spawned campaign workers
(they inherit the parent's `sys.path`) and Dask workers (their pickles name the private modules,
whose import runs this module first). Options not taken: loading our packages by file location
under their public names (a user's later ``import models`` would then get ours), and moving
the distribution's folders ahead on `sys.path` (the same, for every import in the process).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

OWN = ("models", "rover_sim", "experiments")
ROOT = Path(__file__).resolve().parents[2]  # the folder that holds costal/, models/, ...
PREFIX = __name__ + "."


def is_ours(top: str) -> bool:
    """Whether the top-level name `top` resolves (or has resolved) to this distribution's folder."""
    module = sys.modules.get(top)
    if module is not None:
        origin = getattr(module, "__file__", None)
    else:
        try:
            spec = importlib.util.find_spec(top)
        except (ImportError, ValueError):
            return False
        origin = spec.origin if spec is not None else None
    return origin is not None and Path(origin).resolve() == ROOT / top / "__init__.py"


class _AliasLoader(importlib.abc.Loader):
    """Gives the already importable public module `public` under the private name."""

    def __init__(self, public: str) -> None:
        self.public = public

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        module = importlib.import_module(self.public)
        self._spec = module.__spec__
        return module

    def exec_module(self, module: ModuleType) -> None:
        # The import system set the private spec on the shared module; the public one is its own.
        module.__spec__ = self._spec


class _Finder(importlib.abc.MetaPathFinder):
    """Resolves ``costal._dist.<own package>[.<module>]``; every other name is left alone."""

    def __init__(self) -> None:
        self.public: dict[str, bool] = {}

    def find_spec(self, fullname: str, path: object = None,
                  target: ModuleType | None = None) -> importlib.machinery.ModuleSpec | None:
        if not fullname.startswith(PREFIX):
            return None
        name = fullname[len(PREFIX):]
        top = name.partition(".")[0]
        if top not in OWN:
            return None
        if top not in self.public:
            self.public[top] = is_ours(top)
        if self.public[top]:
            return importlib.util.spec_from_loader(fullname, _AliasLoader(name))
        if name == top:  # shadowed: our folder, under the private name
            return importlib.util.spec_from_file_location(
                fullname, ROOT / top / "__init__.py", submodule_search_locations=[str(ROOT / top)])
        return None  # a submodule of the private copy: found through its package's __path__


def _install() -> None:
    if not any(isinstance(finder, _Finder) for finder in sys.meta_path):
        sys.meta_path.insert(0, _Finder())


_install()
