"""hetuav from Python.

- ``hetuav.Client``: the HTTP API (``openapi.yaml``) with the standard library only: requests
  and responses are plain dicts, errors raise ``hetuav.ApiError`` (RFC 9457 problem details with
  the JSON pointer of the field at fault), a 503 is retried after its ``Retry-After``.

    import hetuav
    c = hetuav.Client("http://127.0.0.1:8080")
    answer = c.precode({"uavs": [...], "gts": [...], "eves": [...]})

- In-process (the _core extension, pybind11): ``hetuav.precode``, ``evaluate``, ``plan`` and
  ``scenario`` take and return the same dicts without a server; ``hetuav.parallel_env`` is the
  episode environment with PettingZoo's ParallelEnv API (hetuav/env.py).
"""
from .client import ApiError, Client, TransportError
from .core import (evaluate, heuristic_expert, plan, precode, precoder_arrays, scenario,
                   sca_planner, tune_process)
from .env import parallel_env

__all__ = ["ApiError", "Client", "TransportError", "evaluate", "heuristic_expert", "parallel_env",
           "plan", "precode", "precoder_arrays", "scenario", "sca_planner", "tune_process"]
__version__ = "0.1.0"
