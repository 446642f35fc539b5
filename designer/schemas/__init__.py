"""JSON Schemas (draft 2020-12) of designer's outputs, with the unit of every number in its description.

``summary.schema.json`` (``designer run``), ``validation.schema.json`` (``designer validate``) and
``compare.schema.json`` (``designer compare``). Check a file with any JSON Schema validator, e.g.::

    import json, jsonschema
    from designer.schemas import schema
    jsonschema.validate(json.load(open("results/paper/summary.json")), schema("summary"))
"""

from __future__ import annotations

import json
from importlib import resources

#: The outputs that have a schema.
NAMES = ("summary", "validation", "compare")


def schema(name: str) -> dict:
    """The JSON Schema of the output ``name`` ("summary", "validation" or "compare"), as a dict."""
    if name not in NAMES:
        raise ValueError(f"schema name must be one of {', '.join(NAMES)}, got {name!r}")
    return json.loads(resources.files(__name__).joinpath(f"{name}.schema.json").read_text(encoding="utf-8"))
