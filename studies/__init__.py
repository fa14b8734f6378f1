"""Studies: experiments that use dirinv on real data and report what they find (run from the
repository root, e.g. ``python -m studies.learning --quick``)."""
