# Demo squad for the roster screen (`ttpace team` with a roster larger than the team): the demo
# six (data/teams/demo-six.yaml: Ganna and van der Poel, of published figures, and four
# SYNTHETIC rouleurs, data/teams/riders/synthetic-rouleur-*.yaml, labelled so in their cards)
# and Dygert (data/riders/dygert.yaml, published figures): a roster of seven for a line of
# six, so the screen plans up to 7 teams (each of the seven riders left out once).
name: Demo squad
roster: [ganna, vanderpoel, synthetic-rouleur-1, synthetic-rouleur-2, synthetic-rouleur-3, synthetic-rouleur-4, dygert]
size: 6
counted: 4
allow_drops: true
must_finish: []
