team: {pursuers: 23}
world: {map: {seed: 1}}
