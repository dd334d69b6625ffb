"""The staff's commands, ``softrender pack`` and ``softrender course``: their parsers and what they run.

``softrender_tools/cli.py`` adds them when this package is present (it is not in a handout).
"""

from __future__ import annotations


def add_parsers(sub) -> None:
    """Add ``pack`` and ``course`` to the command line's subparsers."""
    k = sub.add_parser("pack", help="build a course handout (--task N -o DIR) or grade one (--check DIR)")
    k.add_argument("--task", type=int, help="the task number (tasks.toml)")
    k.add_argument("--variant", action="append", metavar="POINT=NAME",
                   help="the algorithm the handout keeps for a variation point (repeatable; default: the default)")
    k.add_argument("-o", "--output", help="the handout's folder (must not exist yet)")
    k.add_argument("--check", metavar="DIR", help="grade the handout in DIR: its task tests and its images")
    k.add_argument("--scenes", help="with --check: comma-separated scene names to compare (default: all)")
    k.set_defaults(func=cmd_pack)

    c = sub.add_parser("course", help="a class: roster, one handout per student, grading the submissions")
    cs = c.add_subparsers(dest="course_command", required=True)
    i = cs.add_parser("init", help="make a course folder from a roster (CSV: id,name,email)")
    i.add_argument("folder", metavar="COURSE_DIR")
    i.add_argument("--roster", required=True, metavar="ROSTER.csv")
    i.add_argument("--salt", help="what makes this course's assignment its own (default: random)")
    i.set_defaults(func=cmd_course_init)
    b = cs.add_parser("build", help="one handout per student for a task: COURSE_DIR/handouts/task-N/ID/")
    b.add_argument("folder", metavar="COURSE_DIR")
    b.add_argument("--task", type=int, required=True)
    b.set_defaults(func=cmd_course_build)
    g = cs.add_parser("grade", help="grade a task's submissions: COURSE_DIR/reports/task-N/{grades.csv,index.html}")
    g.add_argument("folder", metavar="COURSE_DIR")
    g.add_argument("submissions", metavar="SUBMISSIONS_DIR", help="a folder of submission-ID-taskN.zip files")
    g.add_argument("--task", type=int, required=True)
    g.add_argument("--seconds", type=float, help="wall-clock limit per submission (default: course.toml)")
    g.add_argument("--memory-mb", type=int, help="address-space limit per submission (default: course.toml)")
    g.add_argument("--tests", help="comma-separated pytest node ids instead of the task's (a quicker pass)")
    g.add_argument("--scenes", help="comma-separated scene names instead of the task's")
    g.set_defaults(func=cmd_course_grade)


def cmd_pack(args) -> int:
    from softrender_tools.pack import PackError, build_handout, check_handout

    if args.check:
        if args.task is not None or args.variant or args.output:
            raise PackError("--check DIR grades a handout; it takes no --task, --variant or -o")
        scenes = [s.strip() for s in args.scenes.split(",") if s.strip()] if args.scenes else None
        return check_handout(args.check, scenes)
    if args.task is None or not args.output:
        raise PackError("building a handout needs --task N and -o DIR (or --check DIR to grade one)")
    info = build_handout(args.task, args.variant, args.output)
    print(f"wrote {args.output}: task {info['task']} ({info['title']}), "
          + ", ".join(f"{p}={n}" for p, n in info["variants"].items())
          + f"; to write: {', '.join(info['todo']) or 'nothing'}")
    return 0


def cmd_course_init(args) -> int:
    from softrender_tools.course.build import init_course
    from softrender_tools.course.roster import variants_text

    assigned = init_course(args.folder, args.roster, args.salt)
    print(f"wrote {args.folder}: {len(assigned)} students")
    for sid, choice in assigned.items():
        print(f"  {sid}: {variants_text(choice)}")
    return 0


def cmd_course_build(args) -> int:
    from softrender_tools.course.build import build_task

    build_task(args.folder, args.task)
    return 0


def _names(text):
    return [s.strip() for s in text.split(",") if s.strip()] if text else None


def cmd_course_grade(args) -> int:
    from softrender_tools.course.grade import grade_task

    summary = grade_task(args.folder, args.task, args.submissions, seconds=args.seconds, memory_mb=args.memory_mb,
                         tests=_names(args.tests), scenes=_names(args.scenes))
    print(summary)
    return 0
