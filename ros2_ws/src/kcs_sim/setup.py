from setuptools import find_packages, setup

package_name = 'kcs_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'kcs_sim/sea_states.yaml']),
    ],
    package_data={package_name: ['sea_states.yaml']},
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='KCS autopilot maintainers',
    maintainer_email='maintainers@kcs-autopilot.org',
    description='KCS 3-DOF MMG model, simulator and wind nodes, manoeuvres and benchmark.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'simulator = kcs_sim.simulator_node:main',
            'wind = kcs_sim.wind_node:main',
            'disturbance = kcs_sim.disturbance_node:main',
            'maneuvers = kcs_sim.maneuvers:main',
            'bench = kcs_sim.bench:main',
        ],
    },
)
