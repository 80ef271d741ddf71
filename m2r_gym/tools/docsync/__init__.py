"""Generated blocks in the markdown docs: every benchmark figure they quote comes from one stored run.

A generated block is a pair of HTML comments (invisible once rendered) around text that is rendered,
not written by hand::

    <!-- generated: SOURCE ARGUMENT -->

    ... rendered text ...

    <!-- end generated -->

An opening marker that ends its line opens a *block* (the rendered text sits between blank lines, so
tables and lists stay valid markdown); one followed by more text on its line is *inline*, for a number
inside a sentence: ``… is <!-- generated: bench ratio dynamics: NAME -->0.72<!-- end generated -->× …``
(not at the start of a line: CommonMark reads a line that starts with ``<!--`` as raw HTML).
Markers inside fenced code blocks, or right after a backtick, are ignored, so the docs can show them.

``check(paths)`` lists the blocks whose text differs from what their source renders now (the test suite
runs it over README.md, BENCHMARKS.md and docs/*.md); ``write(paths)`` re-renders them in place. From
the command line: ``m2r docs --check`` / ``m2r docs --write``.

The modules: :mod:`.blocks` (finding the blocks), :mod:`.sync` (check, write), :mod:`.sources` (the registry
:data:`SOURCES`: kind → ``function(argument, root) -> str``, or its ``"module:function"`` path, imported when
first used; :func:`render` dispatches on it, so a new kind is one function and one dict entry), and one
module per family of ``bench`` formats (:mod:`.bench`, :mod:`.headline`, :mod:`.scaling`, over the stored
run of :mod:`.records`). The kinds:

``bench ARGUMENT``
    from the stored run ``docs/benchmarks.json`` (``m2r bench all --json docs/benchmarks.json``); the
    argument's first word picks a format (:data:`~.bench.BENCH_FORMATS`), default ``table``:

    - ``SUITE`` or ``table SUITE``: the suite's records as a table (without its ``(reference)`` rows);
    - ``SUITE: NAME; NAME; …``: only those records, in that order (a name may be a glob, ``*``);
    - ``value|ratio|reference|spread SUITE: NAME``: one number, inline (``2.15 µs``, ``0.72``);
    - ``headline``: the headline statements, each naming the work compared;
    - ``targets``: the headline figures against their targets;
    - ``scaling-table``, ``scaling-growth``, ``scaling-fit``: the scaling suite by module count, its
      growth exponents, and a straight line (fixed + per-module cost) through it.
``file PATH``
    the text of a file (relative to the repository root), verbatim.
``tuned table``, ``tuned realism-table``
    the tuning studies of ``configs/tuned.yaml`` and ``configs/tuned_realism.yaml``
    (:func:`m2r_gym.search.tune.tuning_table`).
``gait table``
    the gait of ``configs/gait.yaml`` (:func:`m2r_gym.search.tune.gait_table`).
"""

from m2r_gym.tools.docsync.blocks import Block, Mismatch, find_blocks
from m2r_gym.tools.docsync.sources import ROOT, SOURCES, render, render_file
from m2r_gym.tools.docsync.sync import check, default_paths, write

__all__ = ["ROOT", "SOURCES", "Block", "Mismatch", "check", "default_paths", "find_blocks", "render", "render_file",
           "write"]  # fmt: skip
