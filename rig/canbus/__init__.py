"""The rig on a CAN bus: DBC codec (cantools), buses, the paced node and a client."""
