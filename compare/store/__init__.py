"""One HDF5 file for every result, written atomically, checksummed, and read back into the same
objects.

>>> import compare
>>> compare.save("results.h5", compare.reproduce())                       # doctest: +SKIP
>>> compare.load("results.h5").comparison.reductions                      # doctest: +SKIP

The modules: :mod:`compare.store.image` (the file as bytes: built in memory, the checksum
header, verified and opened; :class:`NotOurFile`), :mod:`compare.store.mapping` (the dataclass
<-> HDF5 group mapping: :class:`Spec`, :class:`Layout`, :func:`layout`),
:mod:`compare.store.layouts` (the layout of every result class, :func:`save`, :func:`load`),
:mod:`compare.store.legacy` (reading files of the older format version 1), this one (their
public names). The gait library's and the calibration's files are written and read in their
rooms (:mod:`compare.library.store`, :mod:`compare.calibration.store`) on these.
"""

from __future__ import annotations

from .image import (CHECKSUM_MAGIC, FORMAT, FORMAT_VERSION, HDF5_SIGNATURE, LIBVER,
                    USERBLOCK_SIZE, Fingerprint, NotOurFile, ResultsFileChanged, fingerprint,
                    has_group, new_image, open_image, replaceable, target_in_existing_folder,
                    verified_image, written_by_us)
from .layouts import (ATTR, COMPARISON, CROSSVAL, DATA, GA_RESULT, READ_VERSIONS, REFINED,
                      REFINEMENT, REPRODUCTION, RESULTS, ROBOT, SENSITIVITY, SOLUTION, STEP,
                      STORABLE, Results, format_version, load, method_of, run_name, save)
from .mapping import (READ_ERRORS, Attr, Data, Each, Floats, Group, Inline, Layout, Skip, Spec,
                      Table, layout)

__all__ = ["ATTR", "CHECKSUM_MAGIC", "COMPARISON", "CROSSVAL", "DATA", "FORMAT", "FORMAT_VERSION",
           "GA_RESULT", "HDF5_SIGNATURE", "LIBVER", "READ_ERRORS", "READ_VERSIONS", "REFINED",
           "REFINEMENT", "REPRODUCTION", "RESULTS", "ROBOT", "SENSITIVITY", "SOLUTION", "STEP",
           "STORABLE", "USERBLOCK_SIZE", "Attr", "Data", "Each", "Fingerprint", "Floats", "Group",
           "Inline", "Layout", "NotOurFile", "Results", "ResultsFileChanged", "Skip", "Spec",
           "Table", "fingerprint", "format_version", "has_group", "layout", "load", "method_of",
           "new_image", "open_image", "replaceable", "run_name", "save",
           "target_in_existing_folder", "verified_image", "written_by_us"]
