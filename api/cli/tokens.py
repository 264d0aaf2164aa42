"""``hexcot token new ROLE``: a fresh access token for the service, and the line that goes into its token file."""

from __future__ import annotations

import argparse

from .args import RAW, Parser, para
from .errors import EXIT_OK


def cmd_token_new(args: argparse.Namespace) -> int:
    """``hexcot token new ROLE``: a new bearer token and its token-file line."""
    from hexcot.api.auth import new_token

    token, line = new_token(args.role)
    if args.json:
        from .format import print_json

        print_json({"role": args.role, "token": token, "token_file_line": line})
        return EXIT_OK
    print(f"token: {token}")
    print(f"token file line: {line}")
    print("Give the token to the client (it sends 'Authorization: Bearer <token>'); add the line to the file that")
    print("'hexcot serve --token-file FILE' reads. The file holds only the token's SHA-256; the token is not kept.")
    return EXIT_OK


def add_token_command(sub: argparse._SubParsersAction[Parser]) -> None:
    """Register ``token new``."""
    p = sub.add_parser(
        "token",
        help="access tokens for the service (new)",
        formatter_class=RAW,
        description=para(
            "Access tokens for 'hexcot serve --token-file FILE'. A token file has one line per token, "
            "'ROLE sha256:HEX' (the token's SHA-256), roles read, write and admin; '#' starts a comment."
        ),
    )
    tsub = p.add_subparsers(dest="token_command", metavar="ACTION")
    tsub.required = True
    n = tsub.add_parser("new", help="print a fresh random token and its token-file line")
    n.add_argument("role", choices=("read", "write", "admin"), help="what the token may do")
    n.add_argument("--json", action="store_true", help="print one JSON object")
    n.set_defaults(func=cmd_token_new)
