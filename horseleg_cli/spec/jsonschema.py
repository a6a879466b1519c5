"""The JSON Schema of mechanism files, for editors (yaml-language-server) and `horseleg schema`.

The shipped copy is `horseleg.schema.json` at the top of the repository; `make schema` rewrites it
and a test keeps it equal to this function's output.
"""

from __future__ import annotations

from horseleg_cli.spec.schema import MechanismSpec

SCHEMA_ID = "https://horseleg.invalid/schema/mechanism-1.json"


def mechanism_json_schema() -> dict:
    schema = MechanismSpec.model_json_schema()
    head = {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": SCHEMA_ID}
    return {**head, **schema, "title": "horseleg mechanism file (schema_version 1)"}
