"""The accuracy/cost ladder of a scene (``taichifab bench``): rungs (spec), their runs and errors
against the finest (ladder), and the report (report). Importing this package never imports Taichi."""
