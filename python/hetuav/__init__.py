"""hetuav from Python.

- ``hetuav.Client``: the HTTP API (``openapi.yaml``) with the standard library only: requests
  and responses are plain dicts, errors raise ``hetuav.ApiError`` (RFC 9457 problem details with
  the JSON pointer of the field at fault), a 503 is retried after its ``Retry-After``.

    import hetuav
    c = hetuav.Client("http://127.0.0.1:8080")
    answer = c.precode({"uavs": [...], "gts": [...], "eves": [...]})
"""
from .client import ApiError, Client, TransportError

__all__ = ["ApiError", "Client", "TransportError"]
__version__ = "0.1.0"
