"""The site schema compiles no validator when the planner's site module is imported (a refused input never
validates a site), and its unvalidated default instances are what validation makes of an empty mapping."""

import subprocess
import sys

import pytest
from pydantic import BaseModel
from segame_common import site_schema

PROBE = """
import json
from pydantic_core import SchemaValidator
import segame_common.site_schema as s
import segame_planner.site  # with mounting.py, which reads a schema default at import
models = [v for v in vars(s).values() if isinstance(v, type) and issubclass(v, s.Strict)]
print(json.dumps([m.__name__ for m in models if isinstance(m.__pydantic_validator__, SchemaValidator)]))
"""

DEFAULTS = [(model, name, field.default) for model in vars(site_schema).values()
            if isinstance(model, type) and issubclass(model, site_schema.Strict)
            for name, field in model.model_fields.items() if isinstance(field.default, BaseModel)]


def test_importing_the_site_module_builds_no_schema_validator():
    proc = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]"


@pytest.mark.parametrize(("model", "name", "default"), DEFAULTS, ids=lambda v: getattr(v, "__name__", None))
def test_a_default_instance_is_the_validated_empty_mapping(model, name, default):
    assert default == type(default).model_validate({}), f"{model.__name__}.{name}"
    assert default.model_fields_set == set()
