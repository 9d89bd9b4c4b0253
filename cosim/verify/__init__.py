"""`cosim verify`: requirement-based integration tests over any SSP system, with faults.

    testplan      the plan file, read strictly (reader, cases, random_cases: its parts)
    requirements  what a loop must do, by kind, judged on a run (stl: temporal-logic formulas)
    verdicts      three-valued verdicts with margins, and the run they judge
    statistics    statistical requirements: exact intervals, the sequential test
    campaign      statistical requirements judged over a plan's cases; a sequential stop
    runner        running cases on a worker (one Simulation, reset per case), judged there
    case_files    what a case leaves (CSV, figures), made where it ran
    estimate      how long a plan takes, measured on its first case; --max-time
    verification  a plan run whole on cosim.parallel, its folder written whole
    outputs       verdicts.json and JUnit XML; report, figures, campaign_report: report.md/.html
    osp           the faults that OSP scenarios express, as scenario files for libcosim
    cli           the command
    search, falsify, falsify_cli   `cosim falsify`: a requirement's worst case over a [search]'s ranges
"""
