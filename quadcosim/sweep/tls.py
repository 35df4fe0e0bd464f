"""TLS to a Dask scheduler (`--scheduler tls://HOST:PORT`) with Dask's own security settings.

The client's certificates come from Dask's configuration (`distributed.comm.tls.ca-file`,
`distributed.comm.tls.client.cert` and `.key`, in a YAML file or DASK_DISTRIBUTED__COMM__TLS__*
variables); `--tls-ca-file`, `--tls-cert` and `--tls-key` override them for one command.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

from quadcosim.orchestrator.errors import UserError, named

#: The options (by their API names) and the Dask configuration entries they set.
OPTIONS = {
    "tls_ca_file": "distributed.comm.tls.ca-file",
    "tls_cert": "distributed.comm.tls.client.cert",
    "tls_key": "distributed.comm.tls.client.key",
}


def client_config(given: dict[str, str | None]) -> dict[str, str]:
    """Dask configuration entries of the options `given`.

    Parameters:
        given: option -> file, or None.

    Returns:
        Dask configuration key -> file.

    Raises:
        UserError: a file that does not exist.
    """
    config = {}
    for option, path in given.items():
        if path is not None:
            file = Path(path).expanduser().resolve()
            if not file.is_file():
                raise UserError(f"{named(option, path)}: no such file", option, path)
            config[OPTIONS[option]] = str(file)
    return config


def configured(config: dict[str, str]):
    """A context in which Dask's configuration has `config` (nothing to do when it is empty).

    Parameters:
        config: Dask configuration key -> value.

    Returns:
        The context manager.
    """
    if not config:
        return contextlib.nullcontext()
    import dask

    return dask.config.set(config)


def security(address: str):
    """distributed.Security for a client of the scheduler at `address`.

    Parameters:
        address: the scheduler's address.

    Returns:
        Dask's configuration for tls://; None (Dask's default) for other protocols.

    Raises:
        UserError: tls:// lacks certificates.
    """
    if not address.startswith("tls://"):
        return None
    from distributed.security import Security

    found = Security()
    if not (found.tls_ca_file and found.tls_client_cert):
        raise UserError(
            f"{named('scheduler', address)}: a tls:// scheduler needs the CA certificate and this client's "
            "certificate: tls_ca_file=FILE tls_cert=FILE [tls_key=FILE], or Dask's "
            "distributed.comm.tls configuration",
            "scheduler",
            address,
        )
    return found
