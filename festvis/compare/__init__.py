"""Comparing coarticulation models on one utterance: measures, plots, report, video.

What ``festvis compare`` and ``festvis fit`` are made of, one concept per module:

:mod:`~festvis.compare.events`
    which segments the measures look at (bilabials, labiodentals, rounded vowels,
    vowels, pauses), from the phones' features;
:mod:`~festvis.compare.metrics`
    the measures of one trajectory over plain arrays (closure, contact, rounding
    lead, undershoot, range excess, smoothness, rest);
:mod:`~festvis.compare.analysis`
    all of them for one model (:class:`~festvis.compare.analysis.ModelMeasures`);
:mod:`~festvis.compare.reference`
    reference CSV files and the RMSE / correlation against them;
:mod:`~festvis.compare.refset`
    pairs of segmentation and reference files for fitting;
:mod:`~festvis.compare.models`
    the ``--models`` list; :mod:`~festvis.compare.paramsfile` the parameter files
    ``festvis fit`` writes;
:mod:`~festvis.compare.comparison`
    running the models (:func:`~festvis.compare.comparison.compare`);
:mod:`~festvis.compare.table`, :mod:`~festvis.compare.plots`,
:mod:`~festvis.compare.html`, :mod:`~festvis.compare.grid`,
:mod:`~festvis.compare.video`, :mod:`~festvis.compare.outdir`,
:mod:`~festvis.compare.report`
    the report: tables (CSV, Markdown), plots (PNG, SVG), the offline HTML page,
    the side-by-side video, and writing the directory at once.

The fitting driver itself is :mod:`festvis.fit`. Importing this package is cheap:
matplotlib, scipy and the renderer are imported only by the functions that use them.
"""
