"""hetuav's core in-process (the _core extension): the routes' JSON without a server.

Each function takes a request dict as the HTTP route does and returns its answer dict, equal to
the service's (the same api mapping and precoders). Bad requests raise ValueError with the
error code and the JSON pointer of the field at fault."""
import json

import numpy as np

try:
    from . import _core
except ImportError as e:  # the package was built without the bindings
    _core = None
    _why = e


def _ext():
    if _core is None:
        raise ImportError("hetuav was built without its bindings (apt install pybind11-dev "
                          f"python3-dev, then rebuild): {_why}")
    return _core


def _numpy(value):
    """NumPy values in a request: arrays as (nested) lists, complex entries as [re, im]."""
    if isinstance(value, np.ndarray):
        if np.iscomplexobj(value):
            return np.stack([value.real, value.imag], axis=-1).tolist()
        return value.tolist()
    if isinstance(value, (complex, np.complexfloating)):
        return [float(value.real), float(value.imag)]
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def _request(request, name="request"):
    if not isinstance(request, dict):
        raise ValueError(f"{name} must be a dict, got {type(request).__name__}")
    try:
        return json.dumps(request, default=_numpy)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: {e}") from None


def precoder_arrays(answer):
    """The precoders of a precode answer as NumPy: per UAV {"common": (M,) complex,
    "private": (served, M) complex, "served_gts": list}."""
    out = []
    for u in answer["uavs"]:
        c = np.asarray(u["common"], dtype=float)
        p = np.asarray(u["private"], dtype=float).reshape(-1, c.shape[0], 2)
        out.append({"common": c[:, 0] + 1j * c[:, 1], "private": p[..., 0] + 1j * p[..., 1],
                    "served_gts": list(u["served_gts"])})
    return out


def precode(request):
    """/v1/precode in-process: S2DC (or mrt, zf, direct: options.method) for one slot."""
    return json.loads(_ext().precode(_request(request)))


def evaluate(request):
    """/v1/evaluate in-process: rates and F of the caller's precoders."""
    return json.loads(_ext().evaluate(_request(request)))


def plan(request, policies_dir):
    """/v1/plan in-process over the policies of a directory (loaded once per process)."""
    if not isinstance(policies_dir, str):
        raise ValueError(f"policies_dir must be a path string, got {type(policies_dir).__name__}")
    return json.loads(_ext().plan(_request(request), policies_dir))


def scenario(name, scenarios_dir=""):
    """A built-in scenario by name (or a scenario JSON file) as a dict."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a scenario name or file, got {name!r}")
    return json.loads(_ext().scenario(name, scenarios_dir))


def tune_process():
    """Process-wide settings the Ipopt-based precoders want (glibc keeps freed memory; one BLAS
    thread unless OPENBLAS_NUM_THREADS says otherwise). Importing hetuav never does this."""
    _ext().tune_process()


def heuristic_expert(scenario, scenarios_dir=""):
    """The heuristic expert of a scenario: .act(positions) -> each UAV's action index (positions:
    one [x, y] per UAV, e.g. parallel_env.state())."""
    return _ext().HeuristicExpert(scenario, scenarios_dir)


def sca_planner(scenario, scenarios_dir=""):
    """The SCA trajectory planner of a scenario: .act(positions) -> each UAV's action index."""
    return _ext().ScaPlanner(scenario, scenarios_dir)
