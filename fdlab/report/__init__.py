"""The reports a user reads: number formats (:mod:`fdlab.report.numbers`) and the
self-contained ``report.html`` of a processed run (:mod:`fdlab.report.html`)."""
