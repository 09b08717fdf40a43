"""The map page: the flights as a self-contained, offline HTML map with an altitude profile.

It draws missions as their files hold them (:mod:`scoutgcs.mappage.data`), over optional map
layers (:mod:`scoutgcs.mappage.layers`), into one HTML file (:mod:`scoutgcs.mappage.page`).
"""
