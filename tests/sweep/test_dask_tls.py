"""`quadcosim sweep --scheduler tls://HOST:PORT` on a real LocalCluster that requires TLS, with
certificates made here by openssl: the command's --tls-* options and Dask's configuration both
work; a client without certificates, with another CA's, or over tcp:// is refused in one line."""

from __future__ import annotations

import csv
import shutil
import subprocess

import pytest

from quadcosim.cli import main

pytestmark = pytest.mark.slow  # Dask clusters

distributed = pytest.importorskip("distributed")
dask = pytest.importorskip("dask")
if shutil.which("openssl") is None:
    pytest.skip("openssl makes the test's certificates", allow_module_level=True)

SCENARIO = """
description = "released rolled by 0.1 rad at hover trim, short"
stop_time = 0.2
step = 0.002
trim = "hover"

[parameters]
"body.phi0" = 0.1
"""


def openssl(*args: str, cwd) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


def authority(folder, name: str) -> dict[str, str]:
    """A CA and one certificate it signed for 127.0.0.1: {"ca": ..., "cert": ..., "key": ...}."""
    folder.mkdir()
    ec = ("-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes")
    openssl("req", "-x509", *ec, "-keyout", "ca.key", "-out", "ca.pem", "-days", "2", "-subj", f"/CN={name}",
            cwd=folder)  # fmt: skip
    openssl("req", *ec, "-keyout", "key.pem", "-out", "cert.csr", "-subj", "/CN=127.0.0.1", cwd=folder)
    (folder / "san.cnf").write_text("subjectAltName = IP:127.0.0.1, DNS:localhost\n")
    openssl(
        "x509", "-req", "-in", "cert.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
        "-out", "cert.pem", "-days", "2", "-extfile", "san.cnf", cwd=folder,
    )  # fmt: skip
    return {"ca": str(folder / "ca.pem"), "cert": str(folder / "cert.pem"), "key": str(folder / "key.pem")}


@pytest.fixture(scope="module")
def certificates(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tls")
    return authority(folder / "ours", "quadcosim test CA"), authority(folder / "stranger", "another CA")


@pytest.fixture(scope="module")
def cluster(certificates):
    """A scheduler and a worker that accept TLS connections only, from certificates of our CA."""
    ours, _ = certificates
    security = distributed.Security(
        tls_ca_file=ours["ca"],
        **{f"tls_{role}_{p}": ours[p] for role in ("scheduler", "worker", "client") for p in ("cert", "key")},
        require_encryption=True,
    )
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, protocol="tls", security=security,
        host="127.0.0.1", dashboard_address=None,
    ) as running:  # fmt: skip
        assert running.scheduler_address.startswith("tls://")
        yield running


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "roll.toml"
    path.write_text(SCENARIO)
    return str(path)


def sweep(scenario, out, *options) -> int:
    args = ["sweep", scenario, "--param", "controller.Kp1=0.3,0.4", "--no-plot", "--out", str(out)]
    return main([*args, *options])


def flags(files: dict[str, str]) -> list[str]:
    return ["--tls-ca-file", files["ca"], "--tls-cert", files["cert"], "--tls-key", files["key"]]


def test_a_sweep_runs_on_a_tls_scheduler_with_the_commands_certificates(
    cluster, certificates, scenario, tmp_path
):
    ours, _ = certificates
    assert sweep(scenario, tmp_path, "--scheduler", cluster.scheduler_address, *flags(ours)) == 0
    with open(tmp_path / "roll-sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(row["controller.Kp1"], row["complete"]) for row in rows] == [("0.3", "True"), ("0.4", "True")]


def test_a_sweep_runs_on_a_tls_scheduler_with_dasks_configuration(
    cluster, certificates, scenario, tmp_path
):
    ours, _ = certificates
    config = {
        "distributed.comm.tls.ca-file": ours["ca"],
        "distributed.comm.tls.client.cert": ours["cert"],
        "distributed.comm.tls.client.key": ours["key"],
    }
    with dask.config.set(config):
        assert sweep(scenario, tmp_path, "--scheduler", cluster.scheduler_address) == 0


def refused(capsys) -> str:
    err = capsys.readouterr().err.splitlines()
    errors = [line for line in err if line.startswith("quadcosim: error:")]
    assert len(errors) == 1 and "Traceback" not in "\n".join(err), err
    return errors[0]


def test_a_client_without_certificates_is_refused_in_one_line(cluster, scenario, tmp_path, capsys):
    address = cluster.scheduler_address
    assert sweep(scenario, tmp_path, "--scheduler", address) == 2
    assert refused(capsys).startswith(f"quadcosim: error: --scheduler {address}: a tls:// scheduler needs")
    assert not (tmp_path / "roll-sweep.csv").exists()


def test_a_client_with_another_cas_certificate_is_refused_in_one_line(
    cluster, certificates, scenario, tmp_path, capsys
):
    _, stranger = certificates
    assert sweep(scenario, tmp_path, "--scheduler", cluster.scheduler_address, *flags(stranger)) == 2
    assert f"--scheduler {cluster.scheduler_address}: cannot reach the scheduler" in refused(capsys)


def test_tcp_to_a_tls_scheduler_is_refused_in_one_line(cluster, scenario, tmp_path, capsys):
    address = cluster.scheduler_address.replace("tls://", "tcp://")
    assert sweep(scenario, tmp_path, "--scheduler", address) == 2
    assert f"--scheduler {address}: cannot reach the scheduler" in refused(capsys)


def test_the_tls_options_name_a_missing_file_or_a_scheduler_without_tls(
    certificates, scenario, tmp_path, capsys
):
    ours, _ = certificates
    missing = str(tmp_path / "nothing.pem")
    assert sweep(scenario, tmp_path, "--scheduler", "tls://127.0.0.1:1", "--tls-cert", missing) == 2
    assert refused(capsys) == f"quadcosim: error: --tls-cert {missing}: no such file"
    assert sweep(scenario, tmp_path, "--scheduler", "tcp://127.0.0.1:1", *flags(ours)) == 2
    line = refused(capsys)
    assert "--tls-ca-file, --tls-cert, --tls-key: for a --scheduler tls://HOST:PORT only" in line, line
