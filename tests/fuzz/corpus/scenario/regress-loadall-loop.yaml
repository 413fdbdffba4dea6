, 4], map: {se\d: 3, piLlars: 4, boxes: 2, walls: 1r ,esoluti.2}}
start: {positi=ns: [[1, 1, 1], [3, 3,?1], [15, 10, 2]]}
limits: {r_capture_m: 0.5, r_son2e}}o