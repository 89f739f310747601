"""A run's trust material (``sapling keys init DIR``) and the Zenoh configuration it turns into.

    DIR/ca.pem, DIR/ca.key            the run's private certificate authority (keep ca.key off the robots)
    DIR/ids/<identity>.pem, .key      one certificate per identity: every service role (sim, mapper, ...),
                                      the supervisor, each host's agent (agent-<host>), the operator (the
                                      command-line tools), a viewer and a router; its common name is the identity
    DIR/access_control.json5          the Zenoh access-control rules (Zenoh's own config format)
    DIR/hosts.json                    the hosts named at init, and the identities made

Zenoh does the cryptography and the enforcement: links are TLS with mutual authentication (both sides show a
certificate of the run's CA; ``transport/link/protocols`` is TLS only, so a plain TCP peer cannot connect),
and ``access_control`` denies by default and grants each identity (its certificate's common name) only its
own keys. Every process of the run applies the same rules to what it receives: a message is accepted when its
*sender* may send it (ingress), and anyone of the run may receive (egress). Certificates name identities,
not hosts (``verify_name_on_connect`` is off: peers dial each other at gossiped addresses, and an identity is
what the rules judge); any certificate of the CA is a member of the run, so ``ca.key`` must stay private.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import re
from dataclasses import dataclass
from pathlib import Path

__all__ = ["IDENTITIES", "KeysError", "TrustDir", "access_control", "add_arguments", "init_keys", "run"]

SERVICE_ROLES = ("sim", "mapper", "global_planner", "frontier_global", "frontier_local", "controller", "explorer",
                 "recorder", "arm_planner", "tour", "supervisor")
"""Identities of the services and the supervisor (a service's identity is its launch-file name)."""
IDENTITIES = (*SERVICE_ROLES, "operator", "viewer", "router")
"""Every identity ``keys init`` makes, besides one ``agent-<host>`` per host."""
_NAME = re.compile(r"^[A-Za-z0-9_\-]+$")
VALID_DAYS = 365


class KeysError(ValueError):
    """A keys directory or an option about it that cannot be used; the message says which and why."""


@dataclass(frozen=True)
class TrustDir:
    """A keys directory made by :func:`init_keys`."""

    path: Path

    def __post_init__(self) -> None:
        if not (self.path / "ca.pem").is_file():
            raise KeysError(f"{self.path} holds no run keys (no ca.pem): create them with sapling keys init "
                            f"{self.path}")

    @property
    def ca(self) -> Path:
        return self.path / "ca.pem"

    @property
    def acl(self) -> Path:
        return self.path / "access_control.json5"

    def cert(self, identity: str) -> tuple[Path, Path]:
        """(certificate, private key) of ``identity``; KeysError when the directory has none."""
        pem, key = self.path / "ids" / f"{identity}.pem", self.path / "ids" / f"{identity}.key"
        if not pem.is_file() or not key.is_file():
            known = sorted(p.stem for p in (self.path / "ids").glob("*.pem"))
            raise KeysError(f"{self.path} has no identity {identity!r}; it has: {', '.join(known)}")
        return pem, key

    def hosts(self) -> list[str]:
        try:
            return list(json.loads((self.path / "hosts.json").read_text())["hosts"])
        except (OSError, ValueError, KeyError):
            return []


def _rule(rule_id: str, messages: list[str], key_exprs: list[str], flows: tuple[str, ...] = ("ingress",)) -> dict:
    return {"id": rule_id, "permission": "allow", "flows": list(flows), "messages": messages, "key_exprs": key_exprs}


def _keys(*paths: str) -> list[str]:
    return [f"sapling/*/{p}" for p in paths]


#: What each identity may *send* (judged on the receiver's ingress): topics it puts, rpc endpoints it answers
#: (declare_queryable + reply) and asks (query). Everyone may receive (subscribe, liveliness) and publish
#: log/stats/health under their own name and hold liveliness tokens under it.
_PUTS = {
    "sim": ("sim/**",),
    "mapper": ("map/**",),
    "controller": ("cmd/base", "nav/status"),
    "tour": ("cmd/base", "nav/tour", "run/progress"),
    "explorer": ("nav/path", "nav/goal", "explore/clusters", "run/pace/explorer", "run/progress"),
    "global_planner": ("nav/planned",),
    "frontier_global": ("explore/frontiers/global", "explore/tree/global"),
    "frontier_local": ("explore/frontiers/local", "explore/tree/local"),
    "arm_planner": ("cmd/arm", "arm/**"),
    "recorder": ("rec/status",),
    "supervisor": ("run/state",),
}
_ANSWERS = {
    "mapper": ("rpc/map",),
    "global_planner": ("rpc/plan", "inst/*/rpc/plan"),
    "arm_planner": ("rpc/arm_plan", "inst/*/rpc/arm_plan"),
    "supervisor": ("rpc/status", "rpc/stop", "rpc/swap", "rpc/plan", "rpc/arm_plan"),
}
_ASKS = {
    "explorer": ("rpc/plan", "rpc/map", "rpc/arm_plan"),
    "global_planner": ("rpc/map",),
    "frontier_global": ("rpc/map",),
    "frontier_local": ("rpc/map",),
    "supervisor": ("inst/**", "rpc/agent/**"),
    "operator": ("rpc/status", "rpc/stop", "rpc/swap"),
}
_RECEIVE = ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"]


def access_control(hosts: list[str]) -> dict:
    """The Zenoh ``access_control`` section for a run with agents on ``hosts``: deny by default; everyone of the
    run may receive; each identity may send only its own keys (see :data:`_PUTS`)."""
    identities = [*IDENTITIES, *(f"agent-{h}" for h in hosts)]
    rules = [_rule("receive", _RECEIVE, ["sapling/**"]),
             _rule("send-to-members", ["put", "delete", "query", "reply", "declare_queryable", "declare_subscriber",
                                       "liveliness_token", "liveliness_query", "declare_liveliness_subscriber"],
                   ["sapling/**"], flows=("egress",))]
    policies = [{"id": "everyone-receives", "rules": ["receive", "send-to-members"], "subjects": ["run"]}]
    subjects = [{"id": "run", "cert_common_names": identities}]
    # a router relays: what reaches a process through it arrives from the router's identity, so the router may
    # send anything; the rules are enforced where the sender's own link ends (at the router, for its peers)
    rules.append(_rule("router-relays", ["put", "delete", "query", "reply", "declare_queryable", "liveliness_token"],
                       ["sapling/**"]))
    subjects.append({"id": "router", "cert_common_names": ["router"]})
    policies.append({"id": "router-relays", "rules": ["router-relays"], "subjects": ["router"]})
    for ident in identities:
        if ident in ("viewer", "router"):
            continue  # a viewer may only receive; the router relays (above)
        own = [ident]
        grants = _keys(*(f"{kind}/{ident}" for kind in ("log", "stats", "health")))
        ident_rules = [_rule(f"{ident}-own", ["put"], grants),
                       _rule(f"{ident}-alive", ["liveliness_token"], _keys(f"alive/{ident}/*"))]
        role = "agent" if ident.startswith("agent-") else ident
        puts = _PUTS.get(role, ())
        if role == "agent":
            host = ident.removeprefix("agent-")
            puts = (f"agent/procs/{host}",)
            answers: tuple[str, ...] = (f"rpc/agent/*/{host}/*",)
        else:
            answers = _ANSWERS.get(role, ())
        if puts:
            ident_rules.append(_rule(f"{ident}-puts", ["put"], _keys(*puts)))
        if answers:
            ident_rules.append(_rule(f"{ident}-answers", ["declare_queryable", "reply"], _keys(*answers)))
        if _ASKS.get(role):
            ident_rules.append(_rule(f"{ident}-asks", ["query"], _keys(*_ASKS[role])))
        rules += ident_rules
        subjects.append({"id": ident, "cert_common_names": own})
        policies.append({"id": f"{ident}-sends", "rules": [r["id"] for r in ident_rules], "subjects": [ident]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}


def _check_name(text: str, what: str) -> str:
    if not _NAME.match(text):
        raise KeysError(f"{what} {text!r} must be letters, digits, '_' or '-'")
    return text


def init_keys(path: Path, hosts: list[str], *, force: bool = False) -> TrustDir:
    """Make a run's trust material in ``path`` (see the module docstring); refuses to overwrite existing keys
    unless ``force``."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    for h in hosts:
        _check_name(h, "host name")
    if len(set(hosts)) != len(hosts):
        raise KeysError(f"--hosts names a host twice: {', '.join(hosts)}")
    path = Path(path)
    if (path / "ca.pem").exists() and not force:
        raise KeysError(f"{path} already holds run keys (ca.pem); a new CA would lock out every host that has the old "
                        "ones. Pass --force to replace them")
    (path / "ids").mkdir(parents=True, exist_ok=True)
    now = dt.datetime.now(dt.UTC)
    start, end = now - dt.timedelta(minutes=5), now + dt.timedelta(days=VALID_DAYS)

    def write_key(key, where: Path) -> None:
        data = key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                 serialization.NoEncryption())
        fd = os.open(where, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "wb") as f:
            f.write(data)

    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "sapling run CA"),
                         x509.NameAttribute(NameOID.ORGANIZATION_NAME, "sapling")])
    ca = (x509.CertificateBuilder().subject_name(ca_name).issuer_name(ca_name).public_key(ca_key.public_key())
          .serial_number(x509.random_serial_number()).not_valid_before(start).not_valid_after(end)
          .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
          .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True,
                                       content_commitment=False, key_encipherment=False, data_encipherment=False,
                                       key_agreement=False, encipher_only=False, decipher_only=False), critical=True)
          .sign(ca_key, hashes.SHA256()))
    (path / "ca.pem").write_bytes(ca.public_bytes(serialization.Encoding.PEM))
    write_key(ca_key, path / "ca.key")
    identities = [*IDENTITIES, *(f"agent-{h}" for h in hosts)]
    for ident in identities:
        key = ec.generate_private_key(ec.SECP256R1())
        cert = (x509.CertificateBuilder()
                .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, ident)]))
                .issuer_name(ca_name).public_key(key.public_key()).serial_number(x509.random_serial_number())
                .not_valid_before(start).not_valid_after(end)
                .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
                # a peer both listens and connects: the same certificate serves both ends of a TLS link
                .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH,
                                                      ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
                .add_extension(x509.SubjectAlternativeName([x509.DNSName(ident.replace("_", "-"))]), critical=False)
                .sign(ca_key, hashes.SHA256()))
        (path / "ids" / f"{ident}.pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))
        write_key(key, path / "ids" / f"{ident}.key")
    (path / "access_control.json5").write_text(json.dumps(access_control(hosts), indent=1))
    (path / "hosts.json").write_text(json.dumps({"hosts": hosts, "identities": identities,
                                                 "valid_until": end.isoformat()}, indent=1))
    return TrustDir(path)


def add_arguments(parser) -> None:
    """The options of `sapling keys`."""
    sub = parser.add_subparsers(dest="keys_command", metavar="ACTION", required=True)
    init = sub.add_parser("init", help="make a run's CA, certificates and access-control rules in DIR",
                          description="Make a run's trust material: a private CA, a certificate and key per identity "
                                      "(every service, the supervisor, the operator, a viewer, a router, an agent per "
                                      "host) and the Zenoh access-control rules. Copy DIR to each host (without ca.key "
                                      "where it is not needed). Example: sapling keys init run-keys --hosts robot,ws")
    init.add_argument("dir", type=Path, metavar="DIR", help="where to write them (created)")
    init.add_argument("--hosts", default="", metavar="NAME,...",
                      help="the hosts that run an agent (sapling agent --name NAME); one agent identity each")
    init.add_argument("--force", action="store_true",
                      help="replace keys already in DIR (every host needs the new ones)")


def run(args) -> int:
    """`sapling keys init`: one line per thing made, or one line of error (exit 2)."""
    import sys

    hosts = [h.strip() for h in args.hosts.split(",") if h.strip()]
    try:
        trust = init_keys(args.dir, hosts, force=args.force)
    except (KeysError, OSError) as exc:
        print(f"sapling keys: error: {exc}", file=sys.stderr)
        return 2
    ids = json.loads((trust.path / "hosts.json").read_text())["identities"]
    print(f"made a run CA and {len(ids)} identities in {trust.path}: {', '.join(ids)}")
    print(f"access control: {trust.acl} (deny by default; each identity sends only its own keys)")
    print(f"keep {trust.path / 'ca.key'} off the robots; every host of the run needs the rest")
    return 0
