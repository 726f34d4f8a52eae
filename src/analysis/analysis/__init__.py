"""Recording, bag I/O, the paper's analysis, outputs and the study, in four layers.

Bottom to top, each importing only those below it (test/test_layers.py): recording, bag I/O
and graph access (recorder, replay, bag reader/writer, flight client, process launcher); the
paper's analysis (frontier, spring, Results 1-3, offline flights); outputs (figures, report,
``analyze``); study orchestration (the study sequence, its offline and graph backends, the
study driver, ``experiment``).
"""
