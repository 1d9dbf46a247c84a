"""The README's Python API blocks in a real Jupyter kernel (nbclient + ipykernel), from a folder
outside the repository: results display as short text and HTML tables, figures as PNG images
without ``%matplotlib``, and a detection without history says how to get its figure."""

from __future__ import annotations

import re
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[1]

#: cells after the README's: each result's display, in the kernel (the last line is the cell's value)
CHECKS = {
    "log": "log",
    "detection": "detection",
    "fit": "fit",
    "door": "door",
    "path": "path",
    "replay": "replay",
    "figure": "fig",
    "no history": "mrrtool.detect_faults(log, threshold='cusum').plot()",
}


def readme_blocks() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Python API"):]
    section = section[: section.index("\n## ", 1)]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("notebook")
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(block) for block in readme_blocks()]
    nb.cells += [nbformat.v4.new_code_cell(code) for code in CHECKS.values()]
    client = NotebookClient(nb, timeout=600, kernel_name="python3", allow_errors=True,
                            resources={"metadata": {"path": str(folder)}})
    client.execute()
    return nb, folder


def _outputs(nb, name: str) -> list:
    return nb.cells[len(readme_blocks()) + list(CHECKS).index(name)].outputs


@pytest.mark.slow
def test_readme_blocks_run_in_a_kernel_from_any_folder(executed):
    nb, folder = executed
    for cell in nb.cells[: len(readme_blocks())]:
        errors = [o for o in cell.outputs if o.output_type == "error"]
        assert errors == [], f"{cell.source[:60]}...: {errors[0].ename}: {errors[0].evalue}" if errors else ""
    assert (folder / "slice.csv").is_file() and (folder / "detection.png").is_file()
    assert not (ROOT / "slice.csv").exists()


@pytest.mark.slow
@pytest.mark.parametrize("name, kind", [("log", "JointLog"), ("detection", "Detection"), ("fit", "FrictionFit"),
                                        ("door", "DoorEstimate"), ("path", "BasePath"), ("replay", "ReplayResult")])
def test_results_display_as_short_text_and_an_html_table(executed, name, kind):
    nb, _ = executed
    (out,) = _outputs(nb, name)
    text = out.data["text/plain"]
    assert text.startswith(f"{kind}(\n  ")  # one field a line
    assert len(text.splitlines()) <= 20 and len(text) < 2500, text  # the dataclass repr was 4-60 KB of arrays
    html = out.data["text/html"]
    assert html.startswith("<div><strong>") and "<table>" in html
    if name in ("detection", "fit", "replay"):  # the per-joint table of to_dataframe()
        assert html.count("<table") == 2 and ">j1<" in html and ">j2<" in html


@pytest.mark.slow
def test_a_figure_shows_as_a_png_without_matplotlib_magic(executed):
    nb, _ = executed
    (out,) = _outputs(nb, "figure")
    assert out.data["image/png"] and "Figure" in out.data["text/plain"]


@pytest.mark.slow
def test_a_detection_without_history_says_how_to_get_its_figure(executed):
    nb, _ = executed
    (out,) = _outputs(nb, "no history")
    assert out.output_type == "error" and out.ename == "InvalidParameter"
    assert out.evalue == ("det: this detection kept no per-sample series to plot; detect with "
                          "mrrtool.detect_faults(log, history=True)")
