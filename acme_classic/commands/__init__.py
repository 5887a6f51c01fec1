"""The commands (docs/FORMATS.md): each console script names a ``main`` here.

    sim.py          acme-sim: one scene run, its frames, stats and checkpoint
    frame_tools.py  acme-animate and acme-export: a run's frames as a GIF or for OVITO, ASE, VMD, ParaView
    sweep.py        acme-sweep: one scene, every combination of some values, on Dask
                    (variants.py makes the runs, measures.py reads each run's numbers)
    plan.py         acme-sim --plan: what a run will cost
    options.py      every command's parser: one ``Parser``, one set of argument types
    report.py       what a command says on stderr: the one progress line, the file an error names
    document.py     a scene file's text edited line by line (acme-sweep's variants, acme-edit's edits)

Every command: ``main(argv=None) -> int``; errors one line on stderr in the
user's words (``acme-sim: --frames must be a whole number ≥ 1, got 'abc'``,
``scene.dat:14: restitution must be in (0, 1], got 1.7``), the nearest
option, choice or keyword suggested for a misspelt one; progress on stderr
(``report.Progress``); a one-line summary on stdout; exit 0 done, 2 bad
input or an output that cannot or must not be written (the path and the
reason, nothing half-written; what may be written is ``outputs``), 3 an
unstable run (acme-sim: the frames so far stay), 130 Ctrl-C.

The layers: the commands import the thesis's modules and the engines, never
the other way; the editor (``edit/``, acme-edit) imports the commands'
``options`` and ``document``; no module here imports another that imports
it back (``tests/test_layout.py`` walks the imports).
"""
