"""Output paths and figures: exact path written, directories refused, targets never destroyed."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest

from jumboctl._outputs import check_output_target, ensure_parent, save_figure


def _fig():
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    return fig


def test_save_figure_writes_exactly_the_path_given(tmp_path: Path) -> None:
    fig = _fig()
    for name, magic in (("a.png", b"\x89PNG"), ("noext", b"\x89PNG"), ("c.svg", b"<?xml")):
        p = save_figure(fig, tmp_path / name)
        assert p == tmp_path / name
        assert p.read_bytes()[: len(magic)] == magic
    # matplotlib appends '.png' to a suffix-less name by itself; nothing like that happened
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.png", "c.svg", "noext"]
    plt.close(fig)


def test_save_figure_refuses_a_directory_and_keeps_the_target_on_failure(tmp_path: Path) -> None:
    fig = _fig()
    with pytest.raises(OSError) as ei:
        save_figure(fig, tmp_path)
    assert ei.value.filename == str(tmp_path)
    assert not (tmp_path.parent / f"{tmp_path.name}.png").exists()
    target = tmp_path / "keep.png"
    target.write_bytes(b"old")

    def boom(*_a: object, **_k: object) -> None:
        raise OSError(28, "No space left on device")

    fig.savefig = boom  # type: ignore[method-assign]
    with pytest.raises(OSError) as ei:
        save_figure(fig, target)
    assert ei.value.filename == str(target)
    assert target.read_bytes() == b"old"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["keep.png"]  # no temporary left
    plt.close(fig)


def test_check_output_target(tmp_path: Path) -> None:
    check_output_target(tmp_path / "new.csv")  # a new file in an existing directory
    check_output_target(tmp_path / "a" / "b" / "new.csv")  # missing parents will be created
    blocker = tmp_path / "file"
    blocker.write_text("x")
    check_output_target(blocker)  # an existing regular file may be replaced
    for bad, phrase in (
        (tmp_path, "is a directory"),
        (Path("/dev/null"), "not a regular file"),
        (blocker / "x.csv", "not a directory"),
        (blocker / "d" / "x.csv", "not a directory"),
    ):
        with pytest.raises(OSError) as ei:
            check_output_target(bad)
        assert ei.value.filename == str(bad) and phrase in str(ei.value).lower()
    with pytest.raises(OSError) as ei:
        ensure_parent(blocker / "x.csv")
    assert ei.value.filename == str(blocker / "x.csv")


# --------------------------------------------------------------------- the output policy

import os  # noqa: E402

from jumboctl._io import atomic_write_text  # noqa: E402
from jumboctl._outputs import check_outputs, check_suffix  # noqa: E402


def test_an_output_that_is_an_input_is_refused_by_inode(tmp_path: Path) -> None:
    src = tmp_path / "in.db"
    src.write_bytes(b"data")
    alias = tmp_path / "alias.db"
    os.link(src, alias)  # a hard link: another name, the same inode
    for out in (src, alias, tmp_path / "sub" / ".." / "in.db"):
        (tmp_path / "sub").mkdir(exist_ok=True)
        with pytest.raises(OSError, match="input file") as info:
            check_outputs({"--csv": out}, inputs=[src])
        assert info.value.filename == str(out)
    assert src.read_bytes() == b"data"
    check_outputs({"--csv": tmp_path / "other.csv"}, inputs=[src])  # a new file is fine
    with pytest.raises(OSError, match="--csv and --plot are the same file"):
        check_outputs({"--csv": tmp_path / "a.csv", "--plot": tmp_path / "a.csv"})


def test_symbolic_links_are_never_written_through(tmp_path: Path) -> None:
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    link = tmp_path / "out.csv"
    link.symlink_to(victim)
    with pytest.raises(OSError, match="symbolic link") as info:
        check_outputs({"--csv": link})
    assert info.value.filename == str(link)
    with pytest.raises(OSError, match="symbolic link"):
        atomic_write_text(link, "new")  # the writer refuses as well
    assert victim.read_text() == "keep" and link.is_symlink()
    dangling = tmp_path / "dangling.csv"
    dangling.symlink_to(tmp_path / "nowhere.csv")
    with pytest.raises(OSError, match="symbolic link"):
        atomic_write_text(dangling, "x")
    assert not (tmp_path / "nowhere.csv").exists()


def test_the_suffix_must_match_the_file_type(tmp_path: Path) -> None:
    for path, kind in (("x.txt", "csv"), ("x.csv", "parquet"), ("x.csv", "figure"),
                       ("x.yaml", "plan")):  # fmt: skip
        with pytest.raises(OSError, match="does not match the file type"):
            check_suffix(tmp_path / path, kind, "--out")
    for path, kind in (("x.CSV", "csv"), ("x.pq", "parquet"), ("x", "figure"), ("x.svg", "figure"),
                       ("x.json", "plan")):  # fmt: skip
        check_suffix(tmp_path / path, kind)
