"""The built-in controller kinds, one module per family; each kind is one :class:`~actuator_bench.control.base.Kind`.

======================  ===========================================================================
module                  kinds
======================  ===========================================================================
:mod:`.pd`              ``pd``, ``coulomb_ff`` (and the compensators' common base, PD + compensation)
:mod:`.eq42`            ``paper``, ``paper_smooth``, ``paper_smooth_w`` (eq (42) with the paper's observers),
                        ``pd_equiv`` (the PD their correction loop amounts to)
:mod:`.pid`             ``pid``, ``pid_ff``
:mod:`.lugre`           ``lugre``
:mod:`.friedland_park`  ``friedland_park``
:mod:`.dob`             ``dob``
:mod:`.backlash_inverse` ``backlash_inverse``
:mod:`.backlash_servo`   ``backlash_servo`` (the backlash-aware dual-encoder servo of issue 21)
:mod:`.identification`  ``identification`` (the experiment of ``actuator-bench identify``)
======================  ===========================================================================

A new built-in kind: one module here (its gains section, its controller class, its :class:`Kind`) and
one line in :data:`actuator_bench.control.registry.BUILT_IN`. Nothing else names it.
"""
