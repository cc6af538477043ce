"""Side-by-side evaluation of estimator configurations and the hypotheses report
(thesis: "Experimental results", Appendix A and B; SPEC §6).

One job a module:

- :mod:`evo.report.contenders`: what is compared (configs, run folders, hand-set configs, baselines).
- :mod:`evo.report.compare`: simulate each scenario set once, score every contender on it, the tidy table.
- :mod:`evo.report.figures`: fitness over generations, error against movement time, error distributions.
- :mod:`evo.report.drift`: the heading error over time and its growth per minute (issue 13).
- :mod:`evo.report.gyros`: each set against its ``+gyro`` twin, the drift tables, the n/a reasons.
- :mod:`evo.report.hypotheses`: H1-H3 and S1-S3 decided from the table's numbers.
- :mod:`evo.report.markdown`: the ``report.md`` that puts it all together.
"""
