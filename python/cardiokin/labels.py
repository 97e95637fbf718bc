"""The label ids of a heart model, shared by the generators, importers, timing and measures."""

LV, RV, SEPTUM, LA, RA, EXCLUDED = 1, 2, 3, 4, 5, 6

#: Names of the label ids (the `label_names` of a heart Model).
HEART_LABEL_NAMES: dict[int, str] = {LV: "LV", RV: "RV", SEPTUM: "septum", LA: "LA", RA: "RA",
                                     EXCLUDED: "excluded"}
VENTRICULAR_LABELS = (LV, RV, SEPTUM)
#: Their names: the chambers that the ventricular fibre rule knows.
VENTRICULAR_NAMES = tuple(HEART_LABEL_NAMES[label] for label in VENTRICULAR_LABELS)
ATRIAL_LABELS = (LA, RA)
#: A vertex shared by tets of several labels takes the first of them in this order: the AV
#: plane's boundary stays non-contracting, and the septum keeps its whole surface.
LABEL_PRIORITY = (EXCLUDED, SEPTUM, LV, RV, LA, RA)
