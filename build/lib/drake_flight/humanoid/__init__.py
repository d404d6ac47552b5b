"""What both humanoid papers share: the robot YAML (``robot``), putting it into a plant
with joint locking and actuators (``plant``), centroidal quantities and Lemma 1
(``centroidal``), and the generator of the shipped iCub-scale models (``sdf``)."""
