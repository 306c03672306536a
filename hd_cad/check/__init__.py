"""The interference check: the flexspline deformed and placed by the kinematics, the exact
2D engine, the 3D mesh engine, the report and its plots.

:func:`hd_cad.check.run.check` is the library call (returns a
:class:`~hd_cad.check.report.CheckReport`, writes nothing); :func:`hd_cad.check.write.write_check`
writes its files. Modules, each importing only those before it: ``mesh`` (the
:class:`~hd_cad.check.mesh.Mesh` type and mesh helpers; numpy, manifold3d), ``deformation``
(the 2D mapping), ``deform3d`` (a mesh's vertices deformed), ``engine2d``, ``engine3d``,
``report``, ``plots``, ``run``, ``write``. No CAD kernel: meshes of STEP files or built parts
come from :mod:`hd_cad.cad.mesh`, imported only when the check builds or reads them."""
