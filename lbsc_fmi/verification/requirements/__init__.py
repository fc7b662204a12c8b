"""What a run is judged against: the catalogue's requirements and envelope assumptions
(:mod:`.catalogue`), the monitors that measure each requirement's margin on one run
(:mod:`.monitors`), the envelope checks (:mod:`.envelope`) and ride comfort (:mod:`.comfort`)."""
