"""`taiso admin create-centre|create-user`: bootstrap a fresh install from the shell."""

from __future__ import annotations

import argparse
import os
import sys

from server.settings import Settings, SettingsError

# SQLAlchemy, pydantic and the API's schemas load when an action runs, not for --help.


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("admin", help="create centres and staff accounts")
    sub = p.add_subparsers(dest="admin_command", required=True, metavar="ACTION")
    centre = sub.add_parser("create-centre", help="create a community centre")
    centre.add_argument("name")
    centre.set_defaults(func=create_centre)
    user = sub.add_parser("create-user", help="create a staff account in a centre")
    user.add_argument("--centre", required=True, help="centre name")
    user.add_argument("--username", required=True)
    user.add_argument("--name", dest="display_name", help="display name (default: username)")
    user.add_argument("--role", choices=("admin", "caregiver"), default="admin")
    user.add_argument(
        "--password-env", metavar="VAR", help="read the password from this environment variable instead of a prompt"
    )
    user.set_defaults(func=create_user)


def _db():  # a sessionmaker
    from server.db.engine import make_engine, migrate, session_factory

    try:
        url = Settings.from_env().database_url
    except SettingsError as exc:
        raise SystemExit(f"error: {exc}") from None
    migrate(url)
    return session_factory(make_engine(url))


def create_centre(args: argparse.Namespace) -> int:
    from sqlalchemy import select

    from server.db.models import Centre

    name = args.name.strip()
    if not name:
        print("error: the centre name must not be blank", file=sys.stderr)
        return 2
    with _db()() as db:
        if db.scalar(select(Centre).where(Centre.name == name)) is not None:
            print(f"error: a centre named {name!r} exists already", file=sys.stderr)
            return 1
        centre = Centre(name=name)
        db.add(centre)
        db.commit()
        print(f"created centre {centre.id}: {centre.name}")
    return 0


def create_user(args: argparse.Namespace) -> int:
    from fastapi import HTTPException
    from pydantic import ValidationError
    from sqlalchemy import select

    from server.api.schemas import StaffIn
    from server.api.staff import create_staff
    from server.db.models import Centre

    if args.password_env:
        password = os.environ.get(args.password_env, "")
    else:
        import getpass

        password = getpass.getpass("password: ")
    try:
        body = StaffIn(
            username=args.username, display_name=args.display_name or args.username, password=password, role=args.role
        )
    except ValidationError as exc:
        err = exc.errors()[0]
        print(f"error: {'.'.join(map(str, err['loc']))}: {err['msg']}", file=sys.stderr)
        return 2
    with _db()() as db:
        centre = db.scalar(select(Centre).where(Centre.name == args.centre))
        if centre is None:
            print(f"error: no centre named {args.centre!r} (create it first)", file=sys.stderr)
            return 1
        try:
            staff = create_staff(db, centre.id, body)
        except HTTPException as exc:
            detail = exc.detail  # create_staff's refusals carry {"code", "message"}
            print(f"error: {detail['message'] if isinstance(detail, dict) else detail}", file=sys.stderr)
            return 1
        print(f"created {staff.role} {staff.id}: {staff.username} in {centre.name}")
    return 0
