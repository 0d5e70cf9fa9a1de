"""Where a study is: its protocol and its data directory, as every command needs them.

A command names the protocol file, the data directory, or both. With only the data directory,
the protocol is the one stored with the data (the version the latest session used), so a store
can be analysed on its own - an imported study has no protocol file at all.
"""

from __future__ import annotations

import os
from pathlib import Path

from study.protocol import Protocol, ProtocolError, load_protocol, parse_protocol
from study.store import StoreError, StoreReader

DEFAULT_PROTOCOL = Path("protocols/demo.yaml")


def default_protocol() -> Path:
    """``$STUDY_PROTOCOL``, else protocols/demo.yaml."""
    return Path(os.environ.get("STUDY_PROTOCOL", DEFAULT_PROTOCOL))


def locate_study(protocol_path: str | Path | None, data_dir: str | Path | None = None) -> tuple[Protocol, Path]:
    """The validated protocol and the data directory.

    ``protocol_path`` given: that protocol, and ``data_dir`` or else the protocol's own ``data_dir``.
    Only ``data_dir``: the protocol stored in its store (`stored_protocol`). Neither: `default_protocol`.
    """
    if protocol_path is None and data_dir is not None:
        return stored_protocol(data_dir), Path(data_dir)
    protocol = load_protocol(protocol_path if protocol_path is not None else default_protocol())
    return protocol, Path(data_dir) if data_dir else Path(protocol.data_dir)


def stored_protocol(data_dir: str | Path) -> Protocol:
    """The protocol version of the store's latest session (the latest stored version if none ran);
    StoreError when there is no store or it holds no protocol."""
    with StoreReader(data_dir) as reader:
        versions = reader.protocol_texts()
    if not versions:
        raise StoreError(f"the store in {data_dir} holds no protocol yet; name the protocol file (--protocol)")
    used = [v for v in versions if v["last_session"] is not None]
    chosen = max(used, key=lambda v: v["last_session"]) if used else versions[-1]
    try:
        return parse_protocol(chosen["text"], f"{Path(data_dir) / 'study.db'}: stored protocol {chosen['hash'][:12]}")
    except ProtocolError as exc:
        raise StoreError(f"the protocol stored in {data_dir} no longer validates with this code ({exc}); "
                         "name a protocol file (--protocol)") from None
