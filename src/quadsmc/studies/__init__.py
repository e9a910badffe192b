"""The studies: run, sweep, tune, reproduce, bench, side by side on shared
helpers (:mod:`quadsmc.studies.common`); rendering lives in :mod:`quadsmc.report`."""
