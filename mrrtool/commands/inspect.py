"""``mrrtool inspect LOG``."""

import click

from ._base import Command
from ._common import emit_json, flag_hints, optional_robot, parse_topic_options, profile_option, robot_option
from ._types import InputFile


@click.command("inspect", cls=Command)
@click.argument("log_path", type=InputFile(), metavar="LOG")
@robot_option()
@click.option("--topic", "topic_specs", multiple=True, metavar="SIGNAL=TOPIC[:FIELD]",
              help="Read SIGNAL from another topic/field (repeatable).")
@profile_option()
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output (schema mrrtool.inspect/2).")
def command(log_path, robot_spec, topic_specs, profile, as_json):
    """Describe a log: size, compression, start and end (UTC when the stamps are Unix time),
    messages, format, topics (type, count, rate), joints, signals per joint and where each came
    from (default name, found by type, mapped by the user, robot file, profile), gaps and
    non-finite samples. A signal several topics could carry is listed with the --topic flag
    that picks each (exit 0: the file is described, not refused); a message type a built-in
    profile reads suggests its --profile.

    \b
    Example:
      mrrtool inspect run.mcap
      mrrtool inspect panda.bag --profile franka
      mrrtool inspect nightly.bag --json | jq .sources
    """
    from ..log import JOINT_SIGNALS  # numpy: not at --help
    from ..summary import summarize

    with flag_hints():
        summary = summarize(log_path, optional_robot(robot_spec), parse_topic_options(topic_specs), profile)
    if as_json:
        doc = summary.to_dict()
        for choice in doc["ambiguous"]:
            choice["flag"] = _topic_flag(choice)
        for suggestion in doc["suggested_profiles"]:
            suggestion["flag"] = f"--profile {suggestion['profile']}"
        emit_json(doc)
        return 0
    s = summary
    click.echo(f"file       {s.source}")
    if s.size_bytes is not None:
        click.echo(f"size       {_size(s.size_bytes)}")
    click.echo(f"format     {s.format}, compression: {s.compression}")
    click.echo(f"integrity  {s.integrity}")
    if s.file_span is not None:
        assert s.file_start_ns is not None and s.file_end_ns is not None
        click.echo(f"messages   {s.messages}, from {s.file_span[0]} to {s.file_span[1]} "
                   f"({(s.file_end_ns - s.file_start_ns) / 1e9:.3f} s)")
    click.echo(f"start      {s.start_time}")
    click.echo(f"duration   {s.duration_s:.3f} s, {s.n_samples} samples on the joint time base")
    if s.profile:
        click.echo(f"profile    {s.profile}")
    if s.topics:
        click.echo("topics")
        for t in s.topics:
            rate = t.get("rate_hz")
            rate_txt = f"{rate:9.1f} Hz" if rate else " " * 12
            click.echo(f"  {t['topic']:40s} {t.get('count', ''):>8} msgs {rate_txt}  {t.get('type', '')}")
    click.echo(f"joints     {', '.join(s.joint_names) or '(none)'}")
    for signal, names in s.signals.items():
        label = signal if signal in JOINT_SIGNALS else f"{signal} (fields)"
        click.echo(f"  {label:16s} {', '.join(names)}")
    if s.sources:
        click.echo("sources")
        for signal, src in s.sources.items():
            click.echo(f"  {signal:16s} {src['topic']:48s} {src['origin']}")
    if s.ambiguous:
        click.echo("ambiguous  (not read: several topics could carry the signal; pick one with its flag)")
        for c in s.ambiguous:
            click.echo(f"  {c['signal']:16s} {c['topic']:48s} {_topic_flag(c)}  ({c['type']})")
    for p in s.suggested_profiles:
        click.echo(f"suggest    --profile {p['profile']}: {p['topic']} is {p['type']} ({p['description']})")
    if s.truth:
        click.echo(f"truth      {', '.join(s.truth)}")
    for signal, g in s.gaps.items():
        click.echo(f"gaps       {signal}: {g['count']} (longest {g['longest_s']:.4f} s at t={g['longest_at_s']:.3f} s)")
    for signal, nf in s.nonfinite.items():
        click.echo(f"non-finite {signal}: {nf['count']} samples (first {nf['first_column']} at t={nf['first_t_s']:.6f} s)")
    for note in s.notes:
        click.echo(f"note       {note}")
    for problem in s.problems:
        click.echo(f"problem    {problem}")
    return 0


def _topic_flag(choice: dict) -> str:
    """``--topic SIGNAL=TOPIC:FIELD``: the flag that reads ``choice``'s signal from its topic."""
    return f"--topic {choice['mapping']}"


def _size(n: int) -> str:
    """``1234567`` -> ``"1.2 MB (1234567 bytes)"``."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.1f} {unit} ({n} bytes)"
    return f"{n} bytes"
