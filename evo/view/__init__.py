"""The three-part view of a stream (thesis: "Automatic testing"): scene data
(:mod:`evo.view.scene`), drawing (:mod:`evo.view.draw`, :mod:`evo.view.blit`), sources (:mod:`evo.view.sources`),
files (:mod:`evo.view.save`), the interactive player (:mod:`evo.view.player`) and the live
view (:mod:`evo.view.live`)."""
