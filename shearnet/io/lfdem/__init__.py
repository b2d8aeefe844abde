"""LF_DEM's files: parameter keys (:mod:`.schema`), parameter files and their conversion to
internal units (:mod:`.params`), configuration files (:mod:`.config`), LF_DEM's output
tables (:mod:`.output`) and a whole LF_DEM case as a shearnet configuration (:mod:`.compat`)."""
