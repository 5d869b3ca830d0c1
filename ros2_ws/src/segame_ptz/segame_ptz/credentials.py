"""The camera credentials loader lives in segame_common.credentials (shared with the detector and the sim)."""

from segame_common.credentials import MAX_CREDENTIALS_BYTES, CredentialsError, CredentialsFile, load_credentials

__all__ = ["MAX_CREDENTIALS_BYTES", "CredentialsError", "CredentialsFile", "load_credentials"]
