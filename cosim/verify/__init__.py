"""`cosim verify`: requirement-based integration tests over any SSP system, with faults.

    testplan      the plan file, read strictly (reader, cases: its parts)
    requirements  what a loop must do, by kind, judged on a run
    verdicts      three-valued verdicts with margins, and the run they judge
    runner        running cases on a worker (one Simulation, reset per case)
    verification  a plan run whole on cosim.parallel, its folder written whole
    outputs       verdicts.json and JUnit XML; report, figures: report.md/.html
    osp           the faults that OSP scenarios express, as scenario files for libcosim
    cli           the command
"""
