"""Camera credentials from a file or an environment variable, never from argv or parameters' values."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import yaml


class CredentialsError(ValueError):
    pass


def load_credentials(credentials_file: str, env_var: str, username: str) -> tuple[str, str]:
    """(username, password). A file holds YAML {username, password}; an environment variable holds the
    password only and is removed from this process's environment once read, so children never inherit it."""
    if credentials_file:
        path = Path(credentials_file)
        try:
            data = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise CredentialsError(f"credentials_file {path}: cannot read it ({type(exc).__name__})") from None
        if not isinstance(data, dict) or "password" not in data:
            raise CredentialsError(f"credentials_file {path}: needs YAML keys username and password")
        if path.stat().st_mode & (stat.S_IRWXG | stat.S_IRWXO):
            print(f"warning: credentials_file {path} is readable by others; chmod 600 it")
        return str(data.get("username", username)), str(data["password"])
    if env_var:
        password = os.environ.pop(env_var, None)
        if password is None:
            raise CredentialsError(f"credentials_env: environment variable {env_var} is not set")
        return username, password
    raise CredentialsError("no credentials: set credentials_file (YAML username/password) or credentials_env")
