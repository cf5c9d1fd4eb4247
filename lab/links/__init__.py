"""The links real drones have, as test and measurement rigs: MAVProxy as a router or client
(a separate GPL-3 process, the optional ``mavproxy`` extra) and a paced serial line."""
