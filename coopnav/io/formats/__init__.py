"""Other tools' file formats: PyFG factor graphs (:mod:`.pyfg`) and TUM trajectories (:mod:`.tum`)."""
