team: {pursuers: 2}
world: {map: {seed: 1}}
