"""Camera credentials from a file only: never from argv, parameter values or the environment.

The environment is not a place for a password: /proc/<pid>/environ keeps the value the process
started with for its whole life, readable by the same user, whatever os.environ says later. A file
(chmod 600, or systemd's LoadCredential=, which hands the service such a file) is read once.
"""

from __future__ import annotations

import stat
from pathlib import Path
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from segame_common.bounded_load import LoadError, load_yaml, read_bounded
from segame_common.validation import SchemaError, validate

MAX_CREDENTIALS_BYTES = 4096


class CredentialsError(ValueError):
    pass


class CredentialsFile(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    username: Annotated[str, Field(strict=True, min_length=1, max_length=64)]
    password: Annotated[str, Field(strict=True, min_length=1, max_length=128)]

    def __repr__(self) -> str:  # never show the password
        return f"CredentialsFile(username={self.username!r})"

    __str__ = __repr__


def load_credentials(credentials_file: str) -> tuple[str, str]:
    """(username, password) from a YAML file {username, password}; CredentialsError names the problem."""
    if not credentials_file:
        raise CredentialsError("no credentials: set credentials_file (YAML username/password, chmod 600)")
    field = f"credentials_file {credentials_file}"
    try:
        data = load_yaml(read_bounded(credentials_file, field, MAX_CREDENTIALS_BYTES), field, MAX_CREDENTIALS_BYTES)
        creds = validate(CredentialsFile, data, prefix=field, show_input=False)
    except (LoadError, SchemaError) as exc:
        raise CredentialsError(str(exc)) from None
    if Path(credentials_file).stat().st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        print(f"warning: credentials_file {credentials_file} is readable by others; chmod 600 it")
    return creds.username, creds.password
