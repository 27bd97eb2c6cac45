"""Built-in module libraries: one file per library, holding a class of the same name
(``bvs/modules/CaptureCV.py`` defines ``CaptureCV``)."""
