# board/: facts about a box (GPIO line names, camera roles, CPU table, DDS profile, systemd and udev
# files). Data and constexpr tables only. Board files are added here as they land (issue 7).
