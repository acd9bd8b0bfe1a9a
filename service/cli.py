"""The ``babt`` command line: ``serve``, ``worker``, ``keys create|list|revoke|rotate|check``,
``submit`` (a spec to a running service, through ``service.client``);
``run``, ``compare``,
``effects`` and ``paper`` belong to the solver (``solver.cli``) and are handed over unchanged.

Exit status 0 on success; on bad input a one-line error on stderr and status 2; ``keys check``
answers 1 when the key it was given is not (or no longer) valid.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sqlalchemy.orm import Session

    from .tenants.service import KeyInfo

SOLVER_COMMANDS = {
    "run": "run_command",
    "compare": "compare_command",
    "effects": "effects_command",
    "paper": "paper_command",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"{self.prog}: {message}", file=sys.stderr)
        raise SystemExit(2)


def _positive_port(text: str) -> int:
    value = int(text)
    if not 0 < value < 65536:
        raise argparse.ArgumentTypeError(f"{text} is not a TCP port")
    return value


def _count(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text} is negative")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="babt", description="Behind-armour blunt trauma: solver and service")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    serve = sub.add_parser("serve", help="the HTTP API plus N local worker processes")
    serve.add_argument("--host", default="127.0.0.1")
    serve.add_argument("--port", type=_positive_port, default=8000)
    serve.add_argument("--workers", type=_count, default=1, help="worker processes (0: API only)")

    worker = sub.add_parser("worker", help="worker processes only, against DATABASE_URL")
    worker.add_argument("--concurrency", type=_count, default=1)

    keys = sub.add_parser("keys", help="API keys")
    keys_sub = keys.add_subparsers(dest="keys_command", required=True, parser_class=_Parser)
    create = keys_sub.add_parser("create", help="create a key (and the tenant if new)")
    create.add_argument("--tenant", required=True)
    listing = keys_sub.add_parser("list", help="every key: id, tenant, prefix, created, revoked")
    listing.add_argument("--tenant", default=None)
    revoke = keys_sub.add_parser("revoke", help="revoke a key (by id or prefix, see list)")
    revoke.add_argument("key_id", metavar="KEY_ID")
    rotate = keys_sub.add_parser("rotate", help="a new key for a tenant; its old ones revoked")
    rotate.add_argument("--tenant", required=True)
    check = keys_sub.add_parser("check", help="exit 0 when the key in FILE is valid, else 1")
    check.add_argument("--file", required=True, help="a file holding the key (e.g. .babt_key)")
    check.add_argument("--tenant", default=None, help="and it must belong to this tenant")

    from .client.command import add_parser as add_submit_parser

    add_submit_parser(sub)

    for name in SOLVER_COMMANDS:
        sub.add_parser(name, help=f"solver command (babt {name} --help)", add_help=False)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    if args_list and args_list[0] in SOLVER_COMMANDS:
        import solver.cli

        return int(getattr(solver.cli, SOLVER_COMMANDS[args_list[0]])(args_list[1:]))
    args = build_parser().parse_args(args_list)
    logging.basicConfig(
        level=os.environ.get("BABT_LOG_LEVEL", "INFO"),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    logging.getLogger("alembic.runtime.plugins").setLevel(logging.WARNING)
    try:
        if args.command == "serve":
            return serve(args.host, args.port, args.workers)
        if args.command == "worker":
            return work(args.concurrency)
        if args.command == "submit":
            from .client.command import submit_command

            return submit_command(args)
        return keys_command(args)
    except _StartError as exc:
        print(f"babt {args.command}: {exc}", file=sys.stderr)
        return 2


class _StartError(Exception):
    pass


def _prepared_database():  # type: ignore[no-untyped-def]
    """Settings and a database upgraded to the head migration (refusing a newer schema)."""
    import sqlalchemy.exc as sa_exc

    from .db import Database
    from .migrate import SchemaError, upgrade_to_head
    from .settings import Settings

    try:
        settings = Settings()
    except Exception as exc:
        raise _StartError(f"bad setting: {str(exc).splitlines()[0]}") from None
    try:
        db = Database(settings)
        upgrade_to_head(db)
    except SchemaError as exc:
        raise _StartError(str(exc)) from None
    except (sa_exc.ArgumentError, sa_exc.OperationalError, ImportError) as exc:
        raise _StartError(f"database {settings.database_url!r}: {_line(exc)}") from None
    return settings, db


def _line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _tenant_name(tenant: str) -> str:
    if not tenant.strip() or len(tenant) > 100:
        raise _StartError("--tenant must be 1 to 100 characters")
    return tenant.strip()


def keys_command(args: argparse.Namespace) -> int:
    """``babt keys create|list|revoke|rotate|check``."""
    from .tenants import service as keys

    _settings, db = _prepared_database()
    try:
        with db.session(write=True) as session:
            if args.keys_command == "create":
                name = _tenant_name(args.tenant)
                _tenant, key = keys.create_api_key(session, tenant_name=name)
                print(f"API key for tenant {name}: {key}")
            elif args.keys_command == "list":
                _print_keys(keys.list_api_keys(session, tenant_name=args.tenant))
            elif args.keys_command == "revoke":
                info, now = keys.revoke_api_key(session, key_id=args.key_id)
                what = "revoked" if now else "was already revoked"
                print(f"API key {info.id} ({info.prefix}...) of tenant {info.tenant} {what}")
            elif args.keys_command == "rotate":
                name = _tenant_name(args.tenant)
                key, revoked = keys.rotate_api_key(session, tenant_name=name)
                ids = ", ".join(map(str, revoked)) or "none"
                print(f"revoked keys: {ids}; new API key for tenant {name}: {key}")
            else:
                return _check_key(session, args.file, args.tenant)
    except keys.NoSuchKey as exc:
        raise _StartError(str(exc)) from None
    finally:
        db.dispose()
    return 0


def _print_keys(rows: Sequence[KeyInfo]) -> None:
    from .db import iso_utc

    header = ("id", "tenant", "prefix", "created", "revoked")
    table = [header] + [
        (
            str(r.id),
            r.tenant,
            r.prefix,
            iso_utc(r.created_at) or "",
            iso_utc(r.revoked_at) or "-",
        )
        for r in rows
    ]
    widths = [max(len(row[i]) for row in table) for i in range(len(header))]
    for row in table:
        print("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip())


def _check_key(session: Session, path: str, tenant: str | None) -> int:
    from .tenants.service import tenant_for_key

    try:
        key = Path(path).read_text(encoding="utf-8").strip()
    except OSError as exc:
        print(f"babt keys check: {path}: {exc.strerror}", file=sys.stderr)
        return 1
    owner = tenant_for_key(session, key=key) if key else None
    if owner is None or (tenant is not None and owner.name != tenant.strip()):
        print(f"babt keys check: the key in {path} is not a valid key", file=sys.stderr)
        return 1
    print(f"the key in {path} is valid (tenant {owner.name})")
    return 0


def work(concurrency: int) -> int:
    from .engine.worker import WorkerPool

    if concurrency < 1:
        raise _StartError("--concurrency must be at least 1")
    settings, db = _prepared_database()
    db.dispose()
    pool = WorkerPool(settings, concurrency)
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    pool.start()
    logging.getLogger(__name__).info("started %d worker processes", concurrency)
    pool.supervise(stop)
    pool.stop()
    return 0


def serve(host: str, port: int, workers: int) -> int:
    import uvicorn

    from .app import create_app
    from .engine.worker import WorkerPool

    settings, db = _prepared_database()
    pool = WorkerPool(settings, workers) if workers else None
    stop = threading.Event()
    supervisor = None
    if pool is not None:
        pool.start()
        supervisor = threading.Thread(target=pool.supervise, args=(stop,), daemon=True)
        supervisor.start()
    for sig in (signal.SIGTERM, signal.SIGINT):
        # uvicorn re-raises the signal it caught once it has shut down; with this handler in
        # place that is a no-op, so the workers below are stopped and the exit status is 0.
        signal.signal(sig, lambda *_: None)
    try:
        app = create_app(settings, db)
        if pool is not None:  # /readyz waits for these workers (see service.health)
            app.state.local_workers = (pool.supervisor_id, workers)
        config = uvicorn.Config(app, host=host, port=port, log_level="info", access_log=False)
        uvicorn.Server(config).run()
    finally:
        stop.set()
        if pool is not None:
            pool.stop()
        db.dispose()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
