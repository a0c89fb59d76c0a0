"""Control policies other than the CRH controller: the baselines a CRH result is compared with.

Each policy implements `crh_opt.controller.Policy` (mission state in, `Decision` out) and is
registered in the ``crh_opt.policies`` entry-point group, so the core runs it by name without
importing this package. Policies sit downstream of ``bounds`` (the assignment baseline flies the
step model's best sequence) and of the core.
"""
