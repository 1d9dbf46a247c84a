"""Log input/output: every supported format into and out of a JointLog.

How a log travels (``read_log``)::

    detect_format (detect.py)      what the file is, from its content
    topic_map (topics.py)          which topic/field (or CSV column) feeds which signal
    to a RawLog, one Stream per signal:
      ROS1 .bag    open_ros1 (ros1bag.py) -> Container -> read_container (ros_read.py)
      ROS2         open_ros2 (rosbag2.py) -> Container -> read_container
      JSON MCAP    read_mcap_json (mcap_json.py)
      CSV          read_csv (csvlog.py)
    build_log (align.py)           the streams on one time base -> JointLog

A ``Container`` (``container.py``) lists a file's topics and yields raw message batches per
topic: ``ros1bag.py`` (our ROS1 index reader), ``rosbags_container.py`` (rosbags' readers, for
rosbag2 and as the ROS1 fallback) with ``mcap_chunks.py`` (message bytes straight from MCAP
chunks) and ``db3_pages.py`` (from sqlite3 pages); ``thirdparty.py`` has the batch size and the
errors of the libraries under them.
``read_container`` decodes JointState topics column-wise (``codec.py``) and other topics
through rosbags' type stores (``typestore.py``); ``signals.py`` turns the decoded messages into
signals, for the JSON MCAP reader too. Transforms: ``tf.py`` (the graph and its maths),
``tf_read.py`` (read from an open container), ``poses.py`` (a tool's track from a log file).

``write_log`` picks the writer from the extension (``.csv``/``.csv.gz``: ``csvlog.write_csv``,
header first, metadata in the ``NAME.csv.json`` sidecar;
``.bag``, ``.mcap``, ``.db3``: ``writers.write_ros``) and writes atomically. Recorded metadata
(scenario, phases, scalar truth) survives every format. The one place that touches rosbags'
private writer state is ``rosbags_internals.py``. Errors: ``BadInput`` naming the file;
``errors.py`` has the reader-specific subclasses (``TopicNotFound``, ``JointOrderUnknown``,
``UnsortedTimestamps``) the command line turns into flag hints.
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import BadInput, InvalidParameter
from ..log import JointLog
from ..output import atomic_path, environment_failures
from ..profiles import Profile, load_profile
from ..robot import RobotModel
from .align import READER_KEYS, RawLog, Stream, build_log
from .columns import ColumnPattern, merge_columns, parse_patterns, split_topics
from .container import Progress
from .detect import MCAP_MAGIC, ROS1_MAGIC, SQLITE_MAGIC, detect_format, write_format
from .topics import topic_map

if TYPE_CHECKING:
    from .passthrough import CopySource


def read_raw(path: str | Path, robot: RobotModel | None = None, topics: dict[str, str] | None = None,
             *, profile: str | Profile | None = None, progress: Progress | None = None,
             columns: Sequence[str] | None = None, describe: bool = False, digest: bool = False) -> RawLog:
    """The streams of a log as found in the file, before alignment.

    Parameters
    ----------
    path : str or Path
        A log ``read_log`` accepts.
    robot : RobotModel, optional
        Its ``[topics]`` and ``[columns]`` tables and the joint order of ``Float64MultiArray``
        topics and of a plain CSV's named joints.
    topics : dict, optional
        ``{signal: "TOPIC[:FIELD]"}`` overrides (win over the robot's table); for a plain CSV also
        ``{"JOINT:SIGNAL": COLUMN}`` (``columns.py``).
    profile : str or Profile, optional
        A robot-stack profile (``mrrtool.profiles``: a built-in name or a TOML file) placing the
        signals the mapping does not; default: the robot's ``profile``. Its torques are brought
        to the JointLog's side of the gear (``torque_side.py``).
    progress : callable, optional
        ``callback(messages_done, messages_total)`` for bag/MCAP reads
        (``mrrtool.progress.progress_bar`` draws one on a terminal).
    columns : sequence of str, optional
        Column patterns of a plain CSV, ``PATTERN:SIGNAL`` with ``{i}`` (the joint's index) or
        ``{joint}`` (its name): ``["actual_q_{i}:q", "actual_qd_{i}:dq"]`` (``columns.py``).
    describe : bool
        Describe rather than refuse (``inspect``): a signal several topics could carry is not
        read and its candidates are listed in ``meta["ambiguous"]``; a profile's missing topic
        and a joint-count mismatch of JointStates without names go to ``meta["skipped"]``.
    digest : bool
        Take the file's sha256 beside the read, in a thread, for a later ``digests.sha256_of``
        (the ``inputs`` of a result's JSON), where the reader seeks (bag, MCAP, ``.db3``, rosbag2
        folder); a CSV is hashed as it is read either way. Without it ``sha256_of`` reads the
        file again when asked, to the same value.

    Returns
    -------
    RawLog
        One ``Stream`` per signal found (its own sample times, relative to ``t0_ns``) and the
        reader's ``meta`` (``topics``, ``skipped``, ``reader_notes``, ...).

    Raises
    ------
    BadInput
        The file is missing, unreadable, truncated or inconsistent.
    TopicNotFound
        A ``topics`` override names a topic (column, field) the file does not have (a
        ``MissingSignal``, so also a ``BadInput``).
    JointOrderUnknown
        A ``Float64MultiArray`` topic is mapped and no ``robot`` gives the joint order.
    AmbiguousTopic
        A default topic is absent and several topics of a type that carries the signal exist
        (not with ``describe``).
    ProfileTopicMissing
        The profile requires a signal none of its topics for it is in the file (not with
        ``describe``).
    JointCountMismatch
        JointState messages without joint names carry another number of values than ``robot``
        has joints (not with ``describe``).
    InvalidParameter
        ``topics`` names an unknown signal or is not ``TOPIC[:FIELD]``, or has ``JOINT:SIGNAL``
        keys for a file that is not a plain CSV; ``profile`` is unknown; ``columns`` is not a
        list of ``PATTERN:SIGNAL`` or is given for a file that is not a plain CSV.

    Examples
    --------
    >>> import tempfile, numpy as np
    >>> from pathlib import Path
    >>> from mrrtool import JointLog
    >>> from mrrtool.io import read_raw, write_log
    >>> t = np.arange(5) * 0.01
    >>> log = JointLog(t=t, joint_names=("j1", "j2"), q=np.column_stack([t, -t]))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     raw = read_raw(write_log(log, Path(d) / "log.mcap"))
    >>> sorted(raw.streams), raw.streams["q"].names, raw.streams["q"].values.shape
    (['q'], ('j1', 'j2'), (5, 2))
    >>> raw.meta["format"], raw.meta["topics_used"]["q"]
    ('ros2-mcap', '/joint_states:position')
    """
    chosen = _profile(profile, robot)
    patterns = parse_patterns(columns)
    if str(path) == "-":
        return _read_stdin(robot, topics, chosen, progress, patterns, describe)
    fmt = detect_format(path)
    if fmt == "csv":
        return _read_csv(path, robot, topics, chosen, patterns=patterns)
    signal_topics, named = split_topics(topics or {})
    mapping = topic_map(signal_topics, robot.topics if robot else None)
    _check_named_columns(named, fmt, path, patterns)
    if fmt == "mcap":
        from ..digests import hash_beside
        from .mcap_json import read_mcap_json

        if digest:
            hash_beside(path)  # the stream reader tells positions: it cannot read through a HashingFile
        raw = read_mcap_json(Path(path), mapping, robot, progress=progress, profile=chosen, describe=describe)
    else:
        from .ros_read import open_container, read_container

        path = Path(path)
        with open_container(path, fmt, digest) as cont:
            raw = read_container(cont, str(path), fmt, mapping, robot, progress, chosen, describe)
    if chosen is None:
        return raw
    from .torque_side import to_log_side

    raw = to_log_side(raw, chosen, robot)
    raw.meta["profile"] = chosen.name
    return raw


def _profile(profile: str | Profile | None, robot: RobotModel | None) -> Profile | None:
    """The profile asked for, else the robot file's (``BadInput`` naming the file if unknown)."""
    if isinstance(profile, Profile):
        return profile
    if profile is not None:
        return load_profile(profile)
    if robot is None or not robot.profile:
        return None
    try:
        return load_profile(robot.profile)
    except InvalidParameter as err:
        raise BadInput(f"{robot.source or robot.name}: profile {err.problem}") from None


def _check_named_columns(named: dict, fmt: str, path: str | Path, patterns: tuple[ColumnPattern, ...] = ()) -> None:
    """``JOINT:SIGNAL`` keys and column patterns map a plain CSV's columns; elsewhere a mistake."""
    if patterns and fmt != "plain-csv":
        raise InvalidParameter("columns", f"{patterns[0].spec}: a column pattern maps the columns of a plain CSV "
                                          f"file; {path} is a {fmt} log")
    if named and fmt != "plain-csv":
        joint, cols = next(iter(named.items()))
        signal, column = next(iter(cols.items()))
        raise InvalidParameter("topics", f"{joint}:{signal}={column}: JOINT:SIGNAL=COLUMN maps a column of a plain "
                                         f"CSV file; {path} is a {fmt} log (map its signals with SIGNAL=TOPIC[:FIELD])")


#: first bytes of the binary logs that can come on stdin -> the suffix their readers expect
STDIN_BINARY = {ROS1_MAGIC: ".bag", MCAP_MAGIC: ".mcap", SQLITE_MAGIC: ".db3"}


def _read_csv(path: str | Path, robot: RobotModel | None, topics: dict[str, str] | None,
              profile: Profile | None, data: bytes | None = None, patterns: tuple[ColumnPattern, ...] = ()) -> RawLog:
    """A CSV log (``data``: the bytes of ``-`` when already read from stdin)."""
    from .csvlog import read_csv

    signal_topics, named = split_topics(topics or {})
    mapping = topic_map(signal_topics, robot.topics if robot else None)
    columns = merge_columns(robot.columns if robot else {}, named)
    raw = read_csv(path, mapping, columns, robot.joint_names if robot else None, data=data, patterns=patterns)
    _check_named_columns(named, raw.meta["format"], path, patterns)
    if profile is not None:  # a profile names topics; CSV columns are mapped with topics=
        raw.meta["reader_notes"] = [*raw.meta.get("reader_notes", []),
                                    f"profile {profile.name} names topics and does not apply to CSV columns"]
    return raw


def _read_stdin(robot: RobotModel | None, topics: dict[str, str] | None, profile: Profile | None,
                progress: Progress | None, patterns: tuple[ColumnPattern, ...] = (), describe: bool = False) -> RawLog:
    """A log on stdin.

    CSV (or gzip CSV) is parsed from memory; a ROS1 bag, MCAP or sqlite3 file (told by its magic
    bytes) is spooled to a temporary file first, since their readers seek.
    """
    import sys
    import tempfile

    data = sys.stdin.buffer.read()
    suffix = next((sfx for magic, sfx in STDIN_BINARY.items() if data.startswith(magic)), None)
    if suffix is None:
        return _read_csv("-", robot, topics, profile, data=data, patterns=patterns)
    with tempfile.TemporaryDirectory() as folder:
        spooled = Path(folder) / f"stdin{suffix}"
        spooled.write_bytes(data)
        try:
            raw = read_raw(spooled, robot, topics, profile=profile, progress=progress,
                           columns=[p.spec for p in patterns], describe=describe)
        except BadInput as err:
            raise type(err)(str(err).replace(str(spooled), "stdin")) from None
    raw.meta["source"] = "-"
    return raw


def read_log(path: str | Path, robot: RobotModel | None = None, topics: dict[str, str] | None = None,
             *, profile: str | Profile | None = None, sort: bool = False, progress: Progress | None = None,
             drop_incomplete_joints: bool = False, columns: Sequence[str] | None = None,
             digest: bool = False) -> JointLog:
    """Read any supported log into a JointLog.

    Parameters
    ----------
    path : str or Path
        CSV file (``.csv``, ``.csv.gz``), ROS1 ``.bag``, ROS2 bag folder, bare ``.db3`` or
        ``.mcap`` (ROS2), or a non-ROS MCAP with JSON messages; ``-`` reads any of the files
        from stdin. The format is told from the content, not the name.
    robot : RobotModel, optional
        Gives the joint order (and the order of ``Float64MultiArray`` commands) and its
        ``[topics]`` table.
    topics : dict, optional
        ``{signal: "TOPIC[:FIELD]"}`` overrides (win over the robot's table).
    profile : str or Profile, optional
        A robot-stack profile, as for ``read_raw``.
    sort : bool
        Repair decreasing or duplicate timestamps instead of refusing them.
    progress : callable, optional
        ``callback(done, total)`` called while a bag/MCAP is read.
    drop_incomplete_joints : bool
        Leave out, with a note in ``meta["alignment"]``, a joint that a joint signal lacks or
        whose samples are not all finite, instead of refusing the log (``align.build_log``).
    columns : sequence of str, optional
        Column patterns of a plain CSV (``["actual_q_{i}:q", "actual_qd_{i}:dq"]``), as for
        ``read_raw``.
    digest : bool
        Take the input's sha256 beside the read, as for ``read_raw``: for a caller that will
        name the input by its digest (a result's JSON).

    Returns
    -------
    JointLog
        Every signal on the time base of ``q`` (else the first joint signal); ``meta`` says what
        was read, interpolated or skipped.

    Raises
    ------
    BadInput
        As ``read_raw``; also ``UnsortedTimestamps`` (without ``sort``) and a joint-name
        mismatch between signals.
    InvalidParameter
        A bad ``topics`` or ``columns`` value.

    Examples
    --------
    >>> import tempfile, numpy as np
    >>> from pathlib import Path
    >>> from mrrtool import JointLog
    >>> from mrrtool.io import read_log, write_log
    >>> t = np.arange(100) * 0.001
    >>> log = JointLog(t=t, joint_names=("j1",), q=np.sin(t)[:, None], tau_cmd=np.cos(t)[:, None])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     back = [read_log(write_log(log, Path(d) / name)) for name in ("log.csv", "log.bag")]
    >>> [(b.n_samples, b.joint_names, b.meta["format"]) for b in back]
    [(100, ('j1',), 'csv'), (100, ('j1',), 'ros1')]
    >>> all(np.array_equal(b.q, log.q) and np.array_equal(b.tau_cmd, log.tau_cmd) for b in back)
    True
    """
    raw = read_raw(path, robot, topics, profile=profile, progress=progress, columns=columns, digest=digest)
    # a plain CSV's mapped joints are already in the robot's order, and may be a subset of it
    order = robot.joint_names if robot and "joint_columns" not in raw.meta else None
    return build_log(raw, joint_order=order, sort=sort, fresh=True, drop_incomplete_joints=drop_incomplete_joints)


def write_log(log: JointLog, path: str | Path, fmt: str | None = None, inputs: tuple = (), *,
              compression: str | None = None, passthrough: CopySource | None = None) -> Path:
    """Write ``log`` to ``path``, atomically.

    Parameters
    ----------
    log : JointLog
        The log; its recorded ``meta`` (not what a reader filled in) is written too.
    path : str or Path
        The output; ``.csv``, ``.csv.gz`` (plus the metadata sidecar ``PATH.json``), ``.bag``
        (ROS1), ``.mcap`` or ``.db3`` (ROS2).
    fmt : str, optional
        ``csv``, ``ros1``, ``ros2-mcap`` or ``ros2-db3`` when the extension does not tell.
    inputs : tuple of paths
        Paths the output must not overwrite.
    compression : str, optional
        Chunk compression of a ROS log: ``lz4`` or ``bz2`` (``.bag``), ``zstd`` or ``lz4``
        (``.mcap``), ``none`` (``writers.COMPRESSIONS``); default ``writers.DEFAULT_COMPRESSION``:
        zstd chunks in an MCAP file, none in a bag. A CSV is gzipped by its ``.gz`` extension instead.
    passthrough : CopySource, optional
        Other topics of a ROS input to copy into a ROS output unchanged (``passthrough.py``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InvalidParameter
        ``fmt`` is unknown, or not given and the extension does not tell; ``compression`` is
        not one the format's writer has.
    BadInput
        The log's absolute times do not fit a ROS bag (before 1970, or below 1 ns steps).

    Examples
    --------
    >>> import tempfile, numpy as np
    >>> from pathlib import Path
    >>> from mrrtool import JointLog
    >>> from mrrtool.io import read_log, write_log
    >>> log = JointLog(t=np.arange(3) * 0.5, joint_names=("a", "b"), q=np.eye(3)[:, :2],
    ...                truth={"mass": 2.5}, t0_ns=10**18)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     out = write_log(log, Path(d) / "x.db3")
    ...     back = read_log(out)
    >>> out.name, back.t0_ns == log.t0_ns, back.truth["mass"], np.array_equal(back.q, log.q)
    ('x.db3', True, 2.5, True)
    """
    from .writers import check_compression

    kind = write_format(path, fmt)
    compression = check_compression(kind, compression)
    meta = persisted_meta(log)
    with contextlib.ExitStack() as stack:
        side_tmp = None
        tmp = stack.enter_context(atomic_path(path, inputs))  # renamed last: after the sidecar (csvlog.write_csv)
        if kind == "csv" and _regular_target(Path(path)):
            from .csvlog import sidecar_path

            side_tmp = stack.enter_context(atomic_path(sidecar_path(path), inputs))
        try:
            if kind == "csv":
                from .csvlog import write_csv

                with environment_failures(Path(path)):  # a failed write names the CSV, not its sidecar
                    write_csv(log, tmp, meta, compress=str(path).lower().endswith(".gz"), sidecar=side_tmp)
            else:
                from .writers import write_ros

                write_ros(log, tmp, kind, meta, compression, passthrough)
        except BadInput as err:  # name the output, not its temporary file
            raise type(err)(str(err).replace(str(tmp), str(path))) from None
    return Path(path)


def _regular_target(path: Path) -> bool:
    """Whether ``path`` is (or will be) a regular file — a device or pipe gets no CSV sidecar."""
    return not path.exists() or path.is_file()


def persisted_meta(log: JointLog) -> dict:
    """The part of ``log.meta`` that was recorded (not filled in by a reader)."""
    return {k: v for k, v in log.meta.items() if k not in READER_KEYS}


__all__ = ["READER_KEYS", "read_log", "read_raw", "write_log", "detect_format", "RawLog", "Stream", "build_log"]
