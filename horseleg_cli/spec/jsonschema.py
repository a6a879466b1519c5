"""The JSON Schema of mechanism files, for editors (yaml-language-server) and `horseleg schema`.

The shipped copy is `horseleg.schema.json` at the top of the repository; `make schema` rewrites it
and a test keeps it equal to this function's output.
"""

from __future__ import annotations

from pydantic import Field

from horseleg_cli.spec.schema import EXPECT_DESCRIPTION, MechanismSpec
from horseleg_cli.spec.targets import Expectations

SCHEMA_ID = "https://horseleg.invalid/schema/mechanism-1.json"


class _WithExpectations(MechanismSpec):
    # the mechanism schema with its `expect:` block's own, which `spec.load` applies apart (a
    # comment, not a docstring: the class's docstring is the schema's description, MechanismSpec's)
    __doc__ = MechanismSpec.__doc__

    expect: Expectations | None = Field(None, description=EXPECT_DESCRIPTION)


def mechanism_json_schema() -> dict:
    schema = _WithExpectations.model_json_schema()
    head = {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": SCHEMA_ID}
    return {**head, **schema, "title": "horseleg mechanism file (schema_version 1)"}
