"""Running a course: a roster, one handout per student and task, and the class's submissions graded.

::

    softrender course init COURSE_DIR --roster ROSTER.csv [--salt TEXT]
    softrender course build COURSE_DIR --task N
    softrender course grade COURSE_DIR --task N SUBMISSIONS_DIR [--seconds S] [--memory-mb M]

A course folder holds

``course.toml``
    the salt of the assignment, the grading limits and the per-student overrides
    (``[overrides.ID] line = "dda"``), written by ``init`` and edited by the staff;
``roster.csv``
    the class (header ``id,name,email``); add a student by adding a line, then build again;
``staff/assignments.csv``
    each student's algorithm per variation point, once assigned never changed
    (:mod:`.roster`);
``staff/manifest.csv``
    one row per handout built: student, task, variants, handout checksum;
``handouts/task-N/ID/``
    the handouts (:func:`softrender_tools.pack.build_handout`), which the
    grader also uses as the true copy of every file a student must not edit;
``reports/task-N/``
    ``grades.csv``, ``index.html`` and its pictures, the unpacked submissions
    (:mod:`.grade`).

Nothing of this package, of ``tasks.toml`` or of the course folder goes into a handout.
"""
